//! Small multilayer perceptrons on nalgebra: ReLU hidden layers, a linear or tanh output,
//! backpropagation to the weights and to the input (the actor's update needs dQ/da), and Adam.
//! A batch is a matrix with one sample per column.
//!
//! The scalar is a type parameter: training runs in `f32` (the default), which halves the
//! products' and Adam's time (eight lanes per AVX register instead of four; the products were
//! 31 % of a cohort course's CPU, Adam 7 %), and the tests check backpropagation in `f64`, where
//! finite differences resolve it. Every plan is still checked in f64 on the spline the player
//! plays, so the policy's precision is never what validates a motion.

use nalgebra::{DMatrix, DVector, RealField};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// A network's scalar: a float with its matrixmultiply kernel.
pub trait Real: RealField + Copy {
    fn of(x: f64) -> Self;
    fn to_f64(self) -> f64;
    /// matrixmultiply's `sgemm` or `dgemm`, same arguments.
    ///
    /// # Safety
    /// As matrixmultiply's: the pointers hold `m x k`, `k x n` and `m x n` elements at the
    /// given strides, and `c` aliases neither operand.
    #[allow(clippy::too_many_arguments)]
    unsafe fn gemm(
        m: usize,
        k: usize,
        n: usize,
        alpha: Self,
        a: *const Self,
        rsa: isize,
        csa: isize,
        b: *const Self,
        rsb: isize,
        csb: isize,
        beta: Self,
        c: *mut Self,
        rsc: isize,
        csc: isize,
    );
}

impl Real for f32 {
    fn of(x: f64) -> f32 {
        x as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    unsafe fn gemm(
        m: usize,
        k: usize,
        n: usize,
        alpha: f32,
        a: *const f32,
        rsa: isize,
        csa: isize,
        b: *const f32,
        rsb: isize,
        csb: isize,
        beta: f32,
        c: *mut f32,
        rsc: isize,
        csc: isize,
    ) {
        // SAFETY: the caller's contract is sgemm's.
        unsafe {
            matrixmultiply::sgemm(m, k, n, alpha, a, rsa, csa, b, rsb, csb, beta, c, rsc, csc)
        }
    }
}

impl Real for f64 {
    fn of(x: f64) -> f64 {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
    unsafe fn gemm(
        m: usize,
        k: usize,
        n: usize,
        alpha: f64,
        a: *const f64,
        rsa: isize,
        csa: isize,
        b: *const f64,
        rsb: isize,
        csb: isize,
        beta: f64,
        c: *mut f64,
        rsc: isize,
        csc: isize,
    ) {
        // SAFETY: the caller's contract is dgemm's.
        unsafe {
            matrixmultiply::dgemm(m, k, n, alpha, a, rsa, csa, b, rsb, csb, beta, c, rsc, csc)
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Output {
    Linear,
    Tanh,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Layer<T: Real = f32> {
    pub w: DMatrix<T>,
    pub b: DVector<T>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Mlp<T: Real = f32> {
    pub layers: Vec<Layer<T>>,
    pub output: Output,
}

/// What the forward pass keeps for the backward one: each layer's input and pre-activation.
pub struct Cache<T: Real = f32> {
    inputs: Vec<DMatrix<T>>,
    pre: Vec<DMatrix<T>>,
    out: DMatrix<T>,
}

impl<T: Real> Cache<T> {
    pub fn output(&self) -> &DMatrix<T> {
        &self.out
    }
}

#[derive(Debug, Clone)]
pub struct Grads<T: Real = f32> {
    pub w: Vec<DMatrix<T>>,
    pub b: Vec<DVector<T>>,
}

impl<T: Real> Mlp<T> {
    /// Layer sizes from input to output. Hidden layers start uniform in +-1/sqrt(fan_in), the
    /// last one in +-`last_scale` (Lillicrap et al.: near-zero initial outputs). The draws are
    /// f64, so a seed gives the same initial network, rounded, in either precision.
    pub fn new(sizes: &[usize], output: Output, last_scale: f64, rng: &mut impl Rng) -> Mlp<T> {
        let n = sizes.len() - 1;
        let layers = (0..n)
            .map(|k| {
                let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
                let s = if k + 1 == n {
                    last_scale
                } else {
                    1.0 / (fan_in as f64).sqrt()
                };
                Layer {
                    w: DMatrix::from_fn(fan_out, fan_in, |_, _| T::of(rng.random_range(-s..s))),
                    b: DVector::from_fn(fan_out, |_, _| T::of(rng.random_range(-s..s))),
                }
            })
            .collect();
        Mlp { layers, output }
    }

    pub fn input_dim(&self) -> usize {
        self.layers[0].w.ncols()
    }

    pub fn output_dim(&self) -> usize {
        self.layers.last().map_or(0, |l| l.w.nrows())
    }

    pub fn forward(&self, x: &DMatrix<T>) -> DMatrix<T> {
        self.forward_cached(x).out
    }

    pub fn forward_cached(&self, x: &DMatrix<T>) -> Cache<T> {
        let n = self.layers.len();
        let mut inputs = Vec::with_capacity(n);
        let mut pre = Vec::with_capacity(n);
        let mut h = x.clone();
        for (k, layer) in self.layers.iter().enumerate() {
            let mut z = DMatrix::from_fn(layer.b.len(), h.ncols(), |i, _| layer.b[i]);
            gemm(T::one(), (&layer.w, false), (&h, false), T::one(), &mut z);
            inputs.push(h);
            h = if k + 1 < n {
                z.map(|v| v.max(T::zero()))
            } else {
                match self.output {
                    Output::Linear => z.clone(),
                    Output::Tanh => z.map(|v| v.tanh()),
                }
            };
            pre.push(z);
        }
        Cache {
            inputs,
            pre,
            out: h,
        }
    }

    /// Gradients of a loss whose derivative with respect to the output is `dy`: to every weight
    /// and bias, and to the input.
    pub fn backward(&self, cache: &Cache<T>, dy: &DMatrix<T>) -> (Grads<T>, DMatrix<T>) {
        let (g, dx) = self.backward_to(cache, dy, true, true);
        (g.expect("asked for"), dx.expect("asked for"))
    }

    /// [`Mlp::backward`] without the input's gradient, one product fewer: a network's own
    /// update does not need it.
    pub fn backward_weights(&self, cache: &Cache<T>, dy: &DMatrix<T>) -> Grads<T> {
        self.backward_to(cache, dy, true, false)
            .0
            .expect("asked for")
    }

    /// [`Mlp::backward`]'s gradient to the input alone, a product fewer per layer: the actor's
    /// update asks the critic for dQ/da and leaves the critic as it is.
    pub fn backward_input(&self, cache: &Cache<T>, dy: &DMatrix<T>) -> DMatrix<T> {
        self.backward_to(cache, dy, false, true)
            .1
            .expect("asked for")
    }

    fn backward_to(
        &self,
        cache: &Cache<T>,
        dy: &DMatrix<T>,
        to_weights: bool,
        to_input: bool,
    ) -> (Option<Grads<T>>, Option<DMatrix<T>>) {
        let n = self.layers.len();
        let mut dz = match self.output {
            Output::Linear => dy.clone(),
            Output::Tanh => dy.zip_map(&cache.out, |g, y| g * (T::one() - y * y)),
        };
        let mut gw = vec![DMatrix::zeros(0, 0); n];
        let mut gb = vec![DVector::zeros(0); n];
        for k in (0..n).rev() {
            let (w, input) = (&self.layers[k].w, &cache.inputs[k]);
            if to_weights {
                gw[k] = DMatrix::zeros(dz.nrows(), input.nrows());
                gemm(T::one(), (&dz, false), (input, true), T::zero(), &mut gw[k]);
                gb[k] = dz.column_sum();
            }
            if k == 0 && !to_input {
                return (to_weights.then_some(Grads { w: gw, b: gb }), None);
            }
            let mut dh = DMatrix::zeros(w.ncols(), dz.ncols());
            gemm(T::one(), (w, true), (&dz, false), T::zero(), &mut dh);
            if k == 0 {
                return (to_weights.then_some(Grads { w: gw, b: gb }), Some(dh));
            }
            dz = dh.zip_map(
                &cache.pre[k - 1],
                |g, z| if z > T::zero() { g } else { T::zero() },
            );
        }
        unreachable!("a network has at least one layer")
    }

    /// target <- tau * source + (1 - tau) * target.
    pub fn soft_update_from(&mut self, source: &Mlp<T>, tau: f64) {
        let (tau, keep) = (T::of(tau), T::of(1.0 - tau));
        for (t, s) in self.layers.iter_mut().zip(&source.layers) {
            t.w.zip_apply(&s.w, |a, b| *a = tau * b + keep * *a);
            t.b.zip_apply(&s.b, |a, b| *a = tau * b + keep * *a);
        }
    }

    /// All weights and biases, layer by layer (w column-major, then b): the saved form.
    pub fn parameters(&self) -> Vec<T> {
        let mut out = Vec::new();
        for l in &self.layers {
            out.extend_from_slice(l.w.as_slice());
            out.extend_from_slice(l.b.as_slice());
        }
        out
    }

    /// Layer sizes from input to output.
    pub fn sizes(&self) -> Vec<usize> {
        let mut s = vec![self.input_dim()];
        s.extend(self.layers.iter().map(|l| l.w.nrows()));
        s
    }

    /// The inverse of [`Mlp::parameters`]; `None` when the count does not fit the sizes.
    pub fn from_parameters(sizes: &[usize], output: Output, values: &[T]) -> Option<Mlp<T>> {
        let mut layers = Vec::new();
        let mut at = 0;
        for k in 0..sizes.len().checked_sub(1)? {
            let (i, o) = (sizes[k], sizes[k + 1]);
            let w = values.get(at..at + i * o)?;
            at += i * o;
            let b = values.get(at..at + o)?;
            at += o;
            layers.push(Layer {
                w: DMatrix::from_column_slice(o, i, w),
                b: DVector::from_column_slice(b),
            });
        }
        (at == values.len() && !layers.is_empty()).then_some(Mlp { layers, output })
    }
}

/// `c <- alpha op(a) op(b) + beta c`, each operand with whether it is transposed. Every product of
/// a training step goes to matrixmultiply's kernel: nalgebra's `*` falls back to column-by-column
/// loops when a side has at most 5 rows (the critic's output layer has 1), and a `transpose()`
/// copies. Here a transpose is only a swap of the strides. `beta` 0 leaves `c` unread.
fn gemm<T: Real>(
    alpha: T,
    (a, ta): (&DMatrix<T>, bool),
    (b, tb): (&DMatrix<T>, bool),
    beta: T,
    c: &mut DMatrix<T>,
) {
    // (rows, cols, row stride, column stride) of op(x), x column-major.
    let view = |x: &DMatrix<T>, t: bool| {
        let ld = x.nrows() as isize;
        if t {
            (x.ncols(), x.nrows(), ld, 1)
        } else {
            (x.nrows(), x.ncols(), 1, ld)
        }
    };
    let (m, k, rsa, csa) = view(a, ta);
    let (kb, n, rsb, csb) = view(b, tb);
    assert!(
        k == kb && c.nrows() == m && c.ncols() == n,
        "gemm: {m}x{k} times {kb}x{n} into {}x{}",
        c.nrows(),
        c.ncols()
    );
    let csc = m as isize;
    // SAFETY: the shapes are checked above, so a, b and c hold m x k, k x n and m x n elements
    // at these strides; `c` is borrowed mutably, so it aliases neither operand.
    unsafe {
        T::gemm(
            m,
            k,
            n,
            alpha,
            a.as_ptr(),
            rsa,
            csa,
            b.as_ptr(),
            rsb,
            csb,
            beta,
            c.as_mut_ptr(),
            1,
            csc,
        );
    }
}

/// Adam (Kingma & Ba) with the usual betas.
#[derive(Debug, Clone)]
pub struct Adam<T: Real = f32> {
    pub lr: f64,
    m: Grads<T>,
    v: Grads<T>,
    t: i32,
}

impl<T: Real> Adam<T> {
    pub fn new(net: &Mlp<T>, lr: f64) -> Adam<T> {
        let zeros = Grads {
            w: net.layers.iter().map(|l| l.w.map(|_| T::zero())).collect(),
            b: net.layers.iter().map(|l| l.b.map(|_| T::zero())).collect(),
        };
        Adam {
            lr,
            m: zeros.clone(),
            v: zeros,
            t: 0,
        }
    }

    pub fn step(&mut self, net: &mut Mlp<T>, g: &Grads<T>) {
        const B1: f64 = 0.9;
        const B2: f64 = 0.999;
        const EPS: f64 = 1e-8;
        self.t += 1;
        // The bias corrections in f64 (0.999^t is 1 - 1e-3 t for small t), folded into one
        // step size and one epsilon: p -= lr_t m / (sqrt(v) + eps_t), with lr_t = lr sqrt(c2) /
        // c1 and eps_t = eps sqrt(c2), the same update as m / c1 / (sqrt(v / c2) + eps).
        let c1 = 1.0 - B1.powi(self.t);
        let c2 = 1.0 - B2.powi(self.t);
        let lr_t = T::of(self.lr * c2.sqrt() / c1);
        let eps_t = T::of(EPS * c2.sqrt());
        let (b1, b2) = (T::of(B1), T::of(B2));
        let (g1, g2) = (T::of(1.0 - B1), T::of(1.0 - B2));
        // Slices cut to one length, so the loop has no bounds checks and runs several lanes at
        // a time (sqrtps, divps): the same arithmetic, element by element.
        let update = |p: &mut [T], g: &[T], m: &mut [T], v: &mut [T]| {
            let n = p.len();
            let (g, m, v) = (&g[..n], &mut m[..n], &mut v[..n]);
            for i in 0..n {
                m[i] = b1 * m[i] + g1 * g[i];
                v[i] = b2 * v[i] + g2 * g[i] * g[i];
                p[i] -= lr_t * m[i] / (v[i].sqrt() + eps_t);
            }
        };
        for k in 0..net.layers.len() {
            update(
                net.layers[k].w.as_mut_slice(),
                g.w[k].as_slice(),
                self.m.w[k].as_mut_slice(),
                self.v.w[k].as_mut_slice(),
            );
            update(
                net.layers[k].b.as_mut_slice(),
                g.b[k].as_slice(),
                self.m.b[k].as_mut_slice(),
                self.v.b[k].as_mut_slice(),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// loss = sum(c .* net(x)): its gradient with respect to the output is c.
    fn loss(net: &Mlp<f64>, x: &DMatrix<f64>, c: &DMatrix<f64>) -> f64 {
        net.forward(x).component_mul(c).sum()
    }

    #[test]
    fn backpropagation_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for output in [Output::Linear, Output::Tanh] {
            let net = Mlp::<f64>::new(&[5, 7, 6, 3], output, 0.5, &mut rng);
            let x = DMatrix::from_fn(5, 4, |_, _| rng.random_range(-1.0..1.0));
            let c = DMatrix::from_fn(3, 4, |_, _| rng.random_range(-1.0..1.0));
            let cache = net.forward_cached(&x);
            let (g, dx) = net.backward(&cache, &c);
            let only = net.backward_weights(&cache, &c);
            assert_eq!((&only.w, &only.b), (&g.w, &g.b));
            assert_eq!(net.backward_input(&cache, &c), dx);
            let h = 1e-6;
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + a.abs().max(b.abs()));
            for k in 0..net.layers.len() {
                for idx in 0..net.layers[k].w.len() {
                    let (mut p, mut m) = (net.clone(), net.clone());
                    p.layers[k].w.as_mut_slice()[idx] += h;
                    m.layers[k].w.as_mut_slice()[idx] -= h;
                    let fd = (loss(&p, &x, &c) - loss(&m, &x, &c)) / (2.0 * h);
                    assert!(close(fd, g.w[k].as_slice()[idx]), "w{k}[{idx}] {fd}");
                }
                for idx in 0..net.layers[k].b.len() {
                    let (mut p, mut m) = (net.clone(), net.clone());
                    p.layers[k].b[idx] += h;
                    m.layers[k].b[idx] -= h;
                    let fd = (loss(&p, &x, &c) - loss(&m, &x, &c)) / (2.0 * h);
                    assert!(close(fd, g.b[k][idx]), "b{k}[{idx}] {fd}");
                }
            }
            for idx in 0..x.len() {
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp.as_mut_slice()[idx] += h;
                xm.as_mut_slice()[idx] -= h;
                let fd = (loss(&net, &xp, &c) - loss(&net, &xm, &c)) / (2.0 * h);
                assert!(close(fd, dx.as_slice()[idx]), "x[{idx}] {fd}");
            }
        }
    }

    #[test]
    fn every_product_shape_and_transpose_matches_the_textbook_sum() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut random = |r, c| DMatrix::from_fn(r, c, |_, _| rng.random_range(-1.0..1.0));
        // The layers' shapes (1-row outputs, 1-column single states) and odd ones.
        for (m, k, n) in [(1, 64, 64), (64, 1, 64), (64, 64, 1), (3, 5, 7), (7, 2, 1)] {
            for (ta, tb) in [(false, false), (true, false), (false, true), (true, true)] {
                let a = if ta { random(k, m) } else { random(m, k) };
                let b = if tb { random(n, k) } else { random(k, n) };
                let (oa, ob) = (
                    if ta { a.transpose() } else { a.clone() },
                    if tb { b.transpose() } else { b.clone() },
                );
                let c0 = random(m, n);
                let mut c = c0.clone();
                gemm(0.5, (&a, ta), (&b, tb), 2.0, &mut c);
                for i in 0..m {
                    for j in 0..n {
                        let sum: f64 = (0..k).map(|l| oa[(i, l)] * ob[(l, j)]).sum();
                        let expect = 0.5 * sum + 2.0 * c0[(i, j)];
                        assert!(
                            (c[(i, j)] - expect).abs() < 1e-12,
                            "{m}x{k}x{n} ta {ta} tb {tb} at ({i}, {j})"
                        );
                    }
                }
                // beta 0 ignores what c held, NaN included.
                let mut c = DMatrix::from_element(m, n, f64::NAN);
                gemm(1.0, (&a, ta), (&b, tb), 0.0, &mut c);
                assert!(c.iter().all(|x| x.is_finite()));
            }
        }
    }

    /// The f32 network training runs in computes what the f64 one does, to f32's rounding:
    /// forward, and backward to the weights and the input.
    #[test]
    fn single_precision_agrees_with_double() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for output in [Output::Linear, Output::Tanh] {
            let wide = Mlp::<f64>::new(&[16, 64, 64, 4], output, 0.5, &mut rng);
            let narrow = Mlp::<f32>::from_parameters(
                &wide.sizes(),
                output,
                &wide
                    .parameters()
                    .iter()
                    .map(|&v| v as f32)
                    .collect::<Vec<_>>(),
            )
            .unwrap();
            let x = DMatrix::from_fn(16, 64, |_, _| rng.random_range(-1.0..1.0));
            let dy = DMatrix::from_fn(4, 64, |_, _| rng.random_range(-1.0..1.0));
            let (cw, cn) = (
                wide.forward_cached(&x),
                narrow.forward_cached(&x.map(|v| v as f32)),
            );
            let (gw, dxw) = wide.backward(&cw, &dy);
            let (gn, dxn) = narrow.backward(&cn, &dy.map(|v| v as f32));
            let near = |a: &[f64], b: &[f32], what: &str| {
                let scale = a.iter().fold(1e-3_f64, |m, v| m.max(v.abs()));
                for (i, (x, y)) in a.iter().zip(b).enumerate() {
                    assert!(
                        (x - f64::from(*y)).abs() <= 1e-5 * scale,
                        "{what}[{i}]: {x} {y}"
                    );
                }
            };
            near(cw.output().as_slice(), cn.output().as_slice(), "out");
            near(dxw.as_slice(), dxn.as_slice(), "dx");
            for k in 0..wide.layers.len() {
                near(gw.w[k].as_slice(), gn.w[k].as_slice(), "gw");
                near(gw.b[k].as_slice(), gn.b[k].as_slice(), "gb");
            }
        }
    }

    fn fit_regression<T: Real>() -> (f64, f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut net = Mlp::<T>::new(&[1, 32, 1], Output::Linear, 0.1, &mut rng);
        let mut adam = Adam::new(&net, 1e-2);
        let x = DMatrix::from_fn(1, 64, |_, j| T::of(-1.0 + 2.0 * j as f64 / 63.0));
        let y = x.map(|v| T::of((2.0 * v.to_f64()).sin()));
        let mse = |net: &Mlp<T>| {
            (net.forward(&x) - &y)
                .iter()
                .map(|e| e.to_f64().powi(2))
                .sum::<f64>()
                / 64.0
        };
        let before = mse(&net);
        for _ in 0..2000 {
            let cache = net.forward_cached(&x);
            let dy = (&cache.out - &y) * T::of(2.0 / 64.0);
            let (g, _) = net.backward(&cache, &dy);
            adam.step(&mut net, &g);
        }
        (before, mse(&net))
    }

    #[test]
    fn adam_fits_a_small_regression_in_either_precision() {
        for (before, after) in [fit_regression::<f64>(), fit_regression::<f32>()] {
            assert!(after < 0.01 * before && after < 1e-3, "{before} -> {after}");
        }
    }

    #[test]
    fn parameters_round_trip_and_soft_update_interpolates() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let a = Mlp::<f64>::new(&[3, 4, 2], Output::Tanh, 0.1, &mut rng);
        let back = Mlp::from_parameters(&a.sizes(), Output::Tanh, &a.parameters()).unwrap();
        assert_eq!(back, a);
        assert!(Mlp::from_parameters(&[3, 4, 2], Output::Tanh, &[0.0; 5]).is_none());
        let b = Mlp::<f64>::new(&[3, 4, 2], Output::Tanh, 0.1, &mut rng);
        let mut t = a.clone();
        t.soft_update_from(&b, 0.25);
        let (pa, pb, pt) = (a.parameters(), b.parameters(), t.parameters());
        for i in 0..pa.len() {
            assert!((pt[i] - (0.75 * pa[i] + 0.25 * pb[i])).abs() < 1e-12);
        }
    }
}
