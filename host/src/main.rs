use clap::Parser;

/// Stack of the thread that runs the command (bytes). The optimizer's
/// dual-number workspaces (`Model`/`Data` of `Dual<f64, 8>` and of the
/// Hessian's tape scalar, 72 and 80 bytes a scalar) pass through the stack
/// while they are built and cast. The size was set for the second-order
/// duals the Hessian used before (648 bytes a scalar), for which the main
/// thread's 8 MiB was not enough; it has not been measured again since. The address range is reserved, not
/// allocated: pages are touched only as deep as the stack really goes.
const STACK_BYTES: usize = 512 << 20;

fn main() {
    let cli = strider_host::cli::Cli::parse();
    let worker = std::thread::Builder::new().name("strider".into()).stack_size(STACK_BYTES).spawn(move || strider_host::cli::run(cli));
    let result = match worker {
        Ok(handle) => match handle.join() {
            Ok(r) => r,
            Err(_) => {
                eprintln!("error: the command panicked (see the message above)");
                std::process::exit(101);
            }
        },
        Err(e) => {
            eprintln!("error: cannot start the command thread: {e}");
            std::process::exit(1);
        }
    };
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}
