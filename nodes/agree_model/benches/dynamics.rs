//! Times the arm's dynamics, each part alone: `cargo bench -p agree_model --bench dynamics`.

use agree_model::ArmModel;
use std::hint::black_box;
use std::time::Instant;

fn time(name: &str, calls: usize, mut f: impl FnMut(usize)) {
    let start = Instant::now();
    for k in 0..calls {
        f(k);
    }
    let ns = start.elapsed().as_secs_f64() / calls as f64 * 1e9;
    println!("{name:>16}: {ns:7.1} ns/call");
}

fn main() {
    let model = ArmModel::from_defaults();
    let d = &model.dynamics;
    // Postures and velocities over the workspace, so no branch or cache learns one state.
    let states: Vec<([f64; 4], [f64; 4])> = (0..1024)
        .map(|k| {
            let s = k as f64 * 0.37;
            (
                [
                    -0.5 * s.sin(),
                    -0.8 + 0.6 * s.cos(),
                    0.3 * (2.0 * s).sin(),
                    1.0 + 0.5 * s.sin(),
                ],
                [0.5 * s.cos(), -0.4, 0.8 * s.sin(), -1.2 * s.cos()],
            )
        })
        .collect();
    let tau = [0.5, -0.3, 0.2, 0.1];
    let n = 2_000_000;
    let st = |k: usize| &states[k % states.len()];
    time("joint_frames", n, |k| {
        black_box(d.joint_frames(black_box(&st(k).0)));
    });
    time("mass_matrix", n, |k| {
        black_box(d.mass_matrix(black_box(&st(k).0)));
    });
    time("bias_torque", n, |k| {
        let (q, qd) = st(k);
        black_box(d.bias_torque(black_box(q), black_box(qd)));
    });
    time("gravity_torque", n, |k| {
        black_box(d.gravity_torque(black_box(&st(k).0)));
    });
    time("mass_times", n, |k| {
        let (q, qd) = st(k);
        black_box(d.mass_times(black_box(q), black_box(qd)));
    });
    time("rnea at rest", n, |k| {
        let (q, qd) = st(k);
        black_box(d.rnea(black_box(q), &[0.0; 4], black_box(qd), false));
    });
    time("forward", n, |k| {
        let (q, qd) = st(k);
        black_box(d.forward(black_box(q), black_box(qd), &tau));
    });
}
