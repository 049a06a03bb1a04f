//! SROS2 for the AGREE suite: keystores, enclaves and permissions in the layout and formats
//! of `ros2 security`, made from SROS2 policy files, and the check a node runs of its enclave
//! before it joins a secured DDS domain.

pub mod check;
pub mod documents;
pub mod keystore;
pub mod pki;
pub mod policy;

pub use check::{check_domain, check_enclave, EnclaveError, Identity, ENCLAVE_FILES};
pub use documents::{Governance, Protection};
pub use keystore::{generate_artifacts, Keystore, KeystoreError};
pub use pki::Period;
pub use policy::{Enclave, Policy, PolicyError};
