//! Exact derivatives by forward-mode dual numbers through the firmware's
//! dynamics: a function of a few inputs (one collocation point, one interval,
//! one boundary) is evaluated on [`Dual`]`<f64, 8>` numbers, 8 input directions
//! per pass, and its dense Jacobian read off the derivative parts; its
//! weighted Hessian by forward-over-reverse passes on [`Rev`] numbers
//! ([`super::rev`]).

use crate::robots::{NB, NV};
use strider_firmware::model::{Data, Model};
use super::rev::{seeded_inputs, Rev, Tape};
use strider_firmware::scalar::{Dual, Real};

/// Directions per dual pass.
pub const CHUNK: usize = 8;
/// The dual number of the Jacobian passes.
pub type D8 = Dual<f64, CHUNK>;

/// A model and its workspace in one scalar type.
pub struct Ws<T: Real> {
    /// The model, cast to `T`.
    pub model: Model<T, NB, NV>,
    /// Its workspace (boxed: large).
    pub data: Box<Data<T, NB, NV>>,
}

impl<T: Real + Send> Ws<T> {
    /// Cast `model` to `T` and allocate a workspace.
    pub fn new(model: &Model<f64, NB, NV>) -> Self {
        // `Data` of dual numbers is too large for a small thread stack:
        // build it on a thread with a large one
        let data = std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(|| Box::new(Data::<T, NB, NV>::new()))
            .ok()
            .and_then(|h| h.join().ok())
            .unwrap_or_else(|| Box::new(Data::new()));
        Ws { model: model.cast::<T>(), data }
    }
}

/// A vector function that the transcription differentiates: `out = f(z)`.
pub trait Func {
    /// Number of inputs.
    fn n_in(&self) -> usize;
    /// Evaluate into `out` (cleared first by the caller).
    fn eval<T: Real>(&self, ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>);
}

/// Workspaces for values (f64) and Jacobians ([`D8`]).
pub struct Ad {
    /// f64 workspace.
    pub f: Ws<f64>,
    /// Dual workspace.
    pub d: Ws<D8>,
    zd: Vec<D8>,
    outd: Vec<D8>,
}

impl Ad {
    /// Workspaces for `model`.
    pub fn new(model: &Model<f64, NB, NV>) -> Self {
        Ad { f: Ws::new(model), d: Ws::new(model), zd: Vec::new(), outd: Vec::new() }
    }

    /// `out = f(z)`.
    pub fn value<F: Func>(&mut self, f: &F, z: &[f64], out: &mut Vec<f64>) {
        out.clear();
        f.eval(&mut self.f, z, out);
    }

    /// `out = f(z)` and the dense Jacobian `jac` (row-major, `out.len() × z.len()`).
    pub fn jacobian<F: Func>(&mut self, f: &F, z: &[f64], out: &mut Vec<f64>, jac: &mut Vec<f64>) {
        let n = z.len();
        let chunks = n.div_ceil(CHUNK).max(1);
        for c in 0..chunks {
            self.zd.clear();
            self.zd.extend(z.iter().enumerate().map(|(i, &x)| {
                if i / CHUNK == c {
                    D8::variable(x, i % CHUNK)
                } else {
                    D8::constant(x)
                }
            }));
            self.outd.clear();
            f.eval(&mut self.d, &self.zd, &mut self.outd);
            let m = self.outd.len();
            if c == 0 {
                out.clear();
                out.extend(self.outd.iter().map(|d| d.re));
                jac.clear();
                jac.resize(m * n, 0.0);
            }
            for (r, d) in self.outd.iter().enumerate() {
                for k in 0..CHUNK {
                    let i = c * CHUNK + k;
                    if i < n {
                        jac[r * n + i] = d.eps[k];
                    }
                }
            }
        }
    }
}

/// Workspace for weighted Hessians by forward-over-reverse passes
/// ([`super::rev::Rev`] on the thread's tape).
pub struct Ad2 {
    /// The model and its workspace in [`Rev`].
    pub h: Ws<Rev>,
    zr: Vec<Rev>,
    outr: Vec<Rev>,
    adj: Vec<D8>,
    col: Vec<bool>,
}

impl Ad2 {
    /// A workspace for `model`.
    pub fn new(model: &Model<f64, NB, NV>) -> Self {
        Ad2 { h: Ws::new(model), zr: Vec::new(), outr: Vec::new(), adj: Vec::new(), col: Vec::new() }
    }

    /// The weighted Hessian `H = Σ_r w_r ∇²f_r(z)` on the inputs `vars`
    /// (indices into `z`; every other input is held constant), into `h`
    /// (row-major, `vars.len()²`, symmetric). Only the columns (and, by
    /// symmetry, rows) of the positions `cols` (into `vars`) are computed,
    /// [`CHUNK`] per pass; every entry with neither index in `cols` is left
    /// zero, so `cols` must cover the nonzero pattern. Where both indices are
    /// in `cols` the entry is the mean of the two columns' values.
    pub fn hessian<F: Func>(&mut self, f: &F, z: &[f64], w: &[f64], vars: &[usize], cols: &[usize], h: &mut Vec<f64>) {
        let na = vars.len();
        h.clear();
        h.resize(na * na, 0.0);
        let col = &mut self.col;
        col.clear();
        col.resize(na, false);
        for &pc in cols {
            col[pc] = true;
        }
        for chunk in cols.chunks(CHUNK) {
            seeded_inputs(z, vars, chunk, &mut self.zr);
            self.outr.clear();
            f.eval(&mut self.h, &self.zr, &mut self.outr);
            Tape::sweep(&self.outr, w, &mut self.adj);
            for (k, &pc) in chunk.iter().enumerate() {
                for pi in 0..na {
                    let v = self.adj.get(pi).map(|a| a.eps[k]).unwrap_or(0.0);
                    if col[pi] {
                        // both columns computed: the mean of the two,
                        // symmetric in its round-off
                        h[pi * na + pc] += 0.5 * v;
                        h[pc * na + pi] += 0.5 * v;
                    } else {
                        h[pi * na + pc] = v;
                        h[pc * na + pi] = v;
                    }
                }
            }
        }
    }
}

/// Weighted Hessians by second-order forward dual numbers, one
/// `Dual<Dual<f64, 8>, 8>` pass per pair of 8-input chunks: the reference
/// that the tape's Hessians are checked against.
#[cfg(test)]
pub struct Ad2Forward {
    h: Ws<Dual<D8, CHUNK>>,
    zh: Vec<Dual<D8, CHUNK>>,
    outh: Vec<Dual<D8, CHUNK>>,
}

#[cfg(test)]
impl Ad2Forward {
    /// A workspace for `model`.
    pub fn new(model: &Model<f64, NB, NV>) -> Self {
        Ad2Forward { h: Ws::new(model), zh: Vec::new(), outh: Vec::new() }
    }

    /// The dense weighted Hessian on `vars`, as [`Ad2::hessian`] with every
    /// column.
    pub fn hessian<F: Func>(&mut self, f: &F, z: &[f64], w: &[f64], vars: &[usize], h: &mut Vec<f64>) {
        type D88 = Dual<D8, CHUNK>;
        let na = vars.len();
        h.clear();
        h.resize(na * na, 0.0);
        let nc = na.div_ceil(CHUNK);
        for a in 0..nc {
            for b in a..nc {
                self.zh.clear();
                self.zh.extend(z.iter().map(|&x| D88::constant(D8::constant(x))));
                for k in 0..CHUNK {
                    if let Some(&i) = vars.get(a * CHUNK + k) {
                        self.zh[i].re.eps[k] = 1.0;
                    }
                    if let Some(&i) = vars.get(b * CHUNK + k) {
                        self.zh[i].eps[k].re = 1.0;
                    }
                }
                self.outh.clear();
                f.eval(&mut self.h, &self.zh, &mut self.outh);
                for l in 0..CHUNK {
                    let pi = b * CHUNK + l;
                    if pi >= na {
                        break;
                    }
                    for k in 0..CHUNK {
                        let pj = a * CHUNK + k;
                        if pj >= na {
                            break;
                        }
                        let s: f64 = self.outh.iter().zip(w).map(|(o, &wr)| wr * o.eps[l].eps[k]).sum();
                        h[pi * na + pj] = s;
                        h[pj * na + pi] = s;
                    }
                }
            }
        }
    }
}
