//! Faults: uploads complete through dropped, corrupted, duplicated, reordered
//! and delayed frames, and never activate a corrupted or partial table; an
//! upload cut off in the middle leaves the running table unchanged and says so.

use std::time::Duration;

use proptest::prelude::*;
use strider_host::transport::faults::FaultConfig;
use strider_host::transport::upload::{Session, UploadError, UploadOptions};
use strider_shared::gait::GaitTable as WireTable;
use strider_host::transport::Transport;
use strider_tests::{sim_can, sim_serial, table};

fn wire(n: usize) -> WireTable {
    let (header, samples) = table(n).to_wire().unwrap();
    WireTable { header, samples: heapless::Vec::from_slice(&samples).unwrap() }
}

fn faults(dup: f64, reorder: f64, delay: f64) -> FaultConfig {
    FaultConfig { drop: 0.10, corrupt: 0.01, duplicate: dup, reorder, delay, delay_max: Duration::from_millis(5), cut_after: None }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, failure_persistence: None, ..ProptestConfig::default() })]

    /// Serial (one frame per message), 10% dropped and 1% corrupted each way.
    #[test]
    fn serial_upload_survives_faults(seed in any::<u64>(), dup in 0.0..0.05f64, reorder in 0.0..0.05f64, delay in 0.0..0.05f64) {
        let (sim, mut t) = sim_serial(1_000_000);
        sim.set_faults(faults(dup, reorder, delay), faults(dup, reorder, delay), seed);
        let want = wire(200);
        // Chunks of 2 samples: ~100 messages each way, so every case sees faults.
        let opts = UploadOptions { timeout: Duration::from_millis(20), max_retries: 30, chunk_samples: 2, ..Default::default() };
        let mut s = Session::new(&mut t);
        let report = s.upload(&want.header, &want.samples, &opts, &mut |_, _| {}).unwrap();
        sim.run_for(Duration::from_millis(5));
        let c = sim.fault_counts();
        prop_assert!(c[0].dropped + c[1].dropped > 0, "{c:?}");
        sim.with_device(|d| {
            assert_eq!(d.seen.activated.len(), 1, "one activation");
            assert_eq!(d.seen.activated[0], want, "the activated table is the uploaded one");
            assert_eq!(d.link.active_id(), Some(report.id));
        });
    }

    /// CAN: a lost frame loses its whole message (CAN controllers retransmit on
    /// bus errors themselves, so losses are rare): 0.5% dropped, 0.1% corrupted,
    /// duplicates and reordering, chunks of 2 samples.
    ///
    /// Reordering is at most 0.5% per frame. On a bus the frames of one
    /// identifier arrive in the order sent; a swap of two adjacent frames
    /// (the injector's reorder) models a driver with several transmit
    /// mailboxes, and it breaks the whole message. A chunk is about 48
    /// classic frames, so at 2% per frame most attempts of a chunk break,
    /// and 30 retries are not always enough: with 1.8% duplicates and
    /// 1.9% reordering 23 of 160 uploads (10 fault seeds × 16 sessions)
    /// ended in `NoAnswer`; at 0.5% none did.
    #[test]
    fn can_upload_survives_faults(seed in any::<u64>(), fd in any::<bool>(), dup in 0.0..0.02f64, reorder in 0.0..0.005f64) {
        let (sim, mut t) = sim_can(fd);
        let f = FaultConfig { drop: 0.005, corrupt: 0.001, duplicate: dup, reorder, delay: 0.0, delay_max: Duration::ZERO, cut_after: None };
        sim.set_faults(f, f, seed);
        let want = wire(200);
        let opts = UploadOptions { timeout: Duration::from_millis(50), max_retries: 30, chunk_samples: 2, ..Default::default() };
        let mut s = Session::new(&mut t);
        s.upload(&want.header, &want.samples, &opts, &mut |_, _| {}).unwrap();
        sim.run_for(Duration::from_millis(5));
        sim.with_device(|d| {
            assert_eq!(d.seen.activated.len(), 1);
            assert_eq!(d.seen.activated[0], want);
        });
    }
}

#[test]
fn cut_off_upload_leaves_running_table() {
    let (sim, mut t) = sim_serial(1_000_000);
    let a = wire(200);
    let opts = UploadOptions { timeout: Duration::from_millis(20), max_retries: 5, ..Default::default() };
    let mut s = Session::new(&mut t);
    let id_a = s.upload(&a.header, &a.samples, &opts, &mut |_, _| {}).unwrap().id;
    sim.run_for(Duration::from_millis(3));

    // A second table; the cable is pulled after 10 more frames (mid-chunks).
    let mut b = wire(120);
    for smp in b.samples.iter_mut() {
        smp.joints[0].q *= 0.5;
    }
    let sent = sim.fault_counts()[0].frames;
    let cut = FaultConfig { cut_after: Some(sent + 10), ..FaultConfig::NONE };
    sim.reconfigure_faults(cut, FaultConfig::NONE);
    let mut progress = 0;
    let err = s.upload(&b.header, &b.samples, &opts, &mut |d, _| progress = d).unwrap_err();
    assert!(matches!(err, UploadError::NoAnswer { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("running table is unchanged"), "{msg}");
    assert!(progress > 0 && progress < 120, "cut in the middle: {progress}");
    sim.with_device(|d| {
        assert_eq!(d.link.active_table(), Some(&a));
        assert_eq!(d.link.active_id(), Some(id_a));
        assert_eq!(d.seen.activated, vec![a.clone()]);
    });
    // The link stays quiet: the watchdog fires, asks for damping, drops the partial upload.
    sim.run_for(Duration::from_millis(600));
    sim.with_device(|d| {
        assert!(d.seen.damp_cycles > 0, "watchdog asked for damping");
        assert_eq!(d.link.status().receiving, None);
        assert_eq!(d.link.active_table(), Some(&a), "still the first table");
        assert_eq!(d.seen.activated.len(), 1);
    });
}

#[test]
fn cut_off_upload_over_can_leaves_running_table() {
    let (sim, mut t) = sim_can(false);
    let a = wire(200);
    let opts = UploadOptions { timeout: Duration::from_millis(50), max_retries: 4, ..Default::default() };
    let mut s = Session::new(&mut t as &mut dyn Transport);
    s.upload(&a.header, &a.samples, &opts, &mut |_, _| {}).unwrap();
    sim.run_for(Duration::from_millis(3));
    let mut b = wire(200);
    b.samples[100].joints[3].tau_ff = 0.0;
    let sent = sim.fault_counts()[0].frames;
    // Pulled in the middle of a chunk: the firmware holds a partial message.
    sim.reconfigure_faults(FaultConfig { cut_after: Some(sent + 1000), ..FaultConfig::NONE }, FaultConfig::NONE);
    let err = s.upload(&b.header, &b.samples, &opts, &mut |_, _| {}).unwrap_err();
    assert!(matches!(err, UploadError::NoAnswer { stage: strider_host::transport::upload::Stage::Chunk(_), .. }), "{err}");
    assert!(err.to_string().contains("running table is unchanged"));
    sim.run_for(Duration::from_millis(600));
    sim.with_device(|d| {
        assert_eq!(d.link.active_table(), Some(&a));
        assert_eq!(d.seen.activated, vec![a.clone()]);
        assert!(d.seen.damp_cycles > 0);
    });
}
