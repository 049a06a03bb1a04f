//! Random message values for property tests (here and in other crates' tests, e.g. bag round trips).
//!
//! A small deterministic generator instead of `proptest` strategies per type: the types are
//! generated code, and one `Random` impl per type keeps that code simple. Property tests draw the
//! seed from proptest, so failures are still reported with a reproducible seed.

/// SplitMix64: tiny, deterministic, good enough to spread test values.
#[derive(Debug, Clone)]
pub struct Gen {
    state: u64,
}

impl Gen {
    pub fn new(seed: u64) -> Gen {
        Gen { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A length for a sequence or string: mostly short, sometimes empty.
    pub fn length(&mut self) -> usize {
        (self.next_u64() % 5) as usize
    }
}

/// A type that can produce random values of itself.
pub trait Random: Sized {
    fn random(g: &mut Gen) -> Self;
}

macro_rules! random_int {
    ($($t:ty),*) => {$(
        impl Random for $t {
            fn random(g: &mut Gen) -> Self {
                g.next_u64() as $t
            }
        }
    )*};
}
random_int!(u8, i8, u16, i16, u32, i32, u64, i64);

impl Random for bool {
    fn random(g: &mut Gen) -> Self {
        g.next_u64() & 1 == 1
    }
}

// Finite values and the special ones that still compare equal after a round trip (no NaN).
impl Random for f64 {
    fn random(g: &mut Gen) -> Self {
        match g.next_u64() % 8 {
            0 => 0.0,
            1 => -0.0,
            2 => f64::INFINITY,
            3 => f64::MIN_POSITIVE,
            4 => f64::MAX,
            _ => (g.next_u64() as i64) as f64 * 1e-12,
        }
    }
}

impl Random for f32 {
    fn random(g: &mut Gen) -> Self {
        f64::random(g) as f32
    }
}

impl Random for String {
    fn random(g: &mut Gen) -> Self {
        const CHARS: &[char] = &['a', 'z', '_', '/', ' ', '0', 'é', '→', '𝛉'];
        (0..g.length())
            .map(|_| CHARS[(g.next_u64() % CHARS.len() as u64) as usize])
            .collect()
    }
}

impl<T: Random> Random for Vec<T> {
    fn random(g: &mut Gen) -> Self {
        (0..g.length()).map(|_| T::random(g)).collect()
    }
}

impl<T: Random, const N: usize> Random for [T; N] {
    fn random(g: &mut Gen) -> Self {
        std::array::from_fn(|_| T::random(g))
    }
}

/// The 96-byte JointState worked example of the ROS 2 wire notes (stamp 1700000000 s / 500 ns,
/// frame "base", names j1 j2, positions 1 2, velocities 0.5 -0.5, no efforts), as a message.
pub fn wire_example_joint_state() -> crate::sensor_msgs::msg::JointState {
    use crate::builtin_interfaces::msg::Time;
    use crate::std_msgs::msg::Header;
    crate::sensor_msgs::msg::JointState {
        header: Header {
            stamp: Time {
                sec: 1_700_000_000,
                nanosec: 500,
            },
            frame_id: "base".into(),
        },
        name: vec!["j1".into(), "j2".into()],
        position: vec![1.0, 2.0],
        velocity: vec![0.5, -0.5],
        effort: vec![],
    }
}
