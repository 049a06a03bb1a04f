//! CDR (XCDR1) encoding with the 4-byte encapsulation header, as DDS samples and rosbag2 messages
//! carry it. Uses the `cdr-encoding` serde implementation that RustDDS uses, so bytes written here
//! are the bytes ros2-client puts on the wire.

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};

/// Encapsulation identifiers (first two bytes of a serialized payload).
const CDR_BE: [u8; 2] = [0x00, 0x00];
const CDR_LE: [u8; 2] = [0x00, 0x01];

/// Why bytes could not be turned into a message, or a message into bytes.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    #[error("CDR payload of {len} bytes is shorter than the 4-byte encapsulation header")]
    MissingHeader { len: usize },
    #[error(
        "unsupported encapsulation {0:02x?}: expected plain CDR (00 00 big-endian or 00 01 little-endian)"
    )]
    UnknownEncapsulation([u8; 2]),
    #[error("malformed CDR for {type_name}: {source}")]
    Malformed {
        type_name: &'static str,
        #[source]
        source: cdr_encoding::Error,
    },
    #[error("cannot encode {type_name}: {source}")]
    Encode {
        type_name: &'static str,
        #[source]
        source: cdr_encoding::Error,
    },
}

/// Serialize `msg` as little-endian CDR with the encapsulation header `00 01 00 00`.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, CdrError> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&[CDR_LE[0], CDR_LE[1], 0, 0]);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, msg).map_err(|source| {
        CdrError::Encode {
            type_name: std::any::type_name::<T>(),
            source,
        }
    })?;
    Ok(out)
}

/// Deserialize a CDR payload with its encapsulation header. The two option bytes and any trailing
/// padding are ignored (Cyclone DDS may send `00 01 00 0N`). Lengths are checked against the input,
/// so corrupt input gives an error, never a panic or an allocation larger than the input allows.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::MissingHeader { len: bytes.len() });
    }
    let body = &bytes[4..];
    let malformed = |source| CdrError::Malformed {
        type_name: std::any::type_name::<T>(),
        source,
    };
    let (value, _consumed) = match [bytes[0], bytes[1]] {
        CDR_LE => cdr_encoding::from_bytes::<T, LittleEndian>(body).map_err(malformed)?,
        CDR_BE => cdr_encoding::from_bytes::<T, BigEndian>(body).map_err(malformed)?,
        other => return Err(CdrError::UnknownEncapsulation(other)),
    };
    Ok(value)
}
