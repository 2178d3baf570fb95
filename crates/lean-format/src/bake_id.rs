//! The bake id: one 128-bit value that both textures of a pair and their sidecar carry, so a
//! pair that no single bake wrote (a crash between two renames, a file copied from another
//! bake) is detected by any reader.
//!
//! The id is a function of what decides the output bytes: the input's SHA-256, the options
//! that change the output (a canonical text the baker makes: leanbake's
//! `BakeOptions::output_record`) and the generator's
//! version. Bakes stay deterministic byte for byte, and two bakes with the same id wrote the
//! same bytes, so mixing their files is harmless. Where each container keeps it:
//! docs/FORMATS.md ("Bake id").

use std::fmt;

use sha2::{Digest, Sha256};

/// A bake's id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct BakeId(pub [u8; 16]);

impl BakeId {
    /// The id of a bake of an input whose SHA-256 is `input_sha256` (hex), with the output
    /// options described by `options` (a canonical text) and the `generator` string.
    pub fn derive(input_sha256: &str, options: &str, generator: &str) -> Self {
        let mut h = Sha256::new();
        // Length-prefixed fields: no two field lists hash alike.
        for field in ["leanbake bake id 1", generator, input_sha256, options] {
            h.update((field.len() as u64).to_le_bytes());
            h.update(field.as_bytes());
        }
        let digest = h.finalize();
        let mut id = [0; 16];
        id.copy_from_slice(&digest[..16]);
        Self(id)
    }

    /// From 32 hex digits.
    pub fn from_hex(s: &str) -> Option<Self> {
        if s.len() != 32 || !s.is_ascii() {
            return None;
        }
        let mut id = [0; 16];
        for (i, b) in id.iter_mut().enumerate() {
            *b = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).ok()?;
        }
        Some(Self(id))
    }

    /// 32 lower-case hex digits.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
}

impl fmt::Display for BakeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_hex())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_id_depends_on_every_field_and_round_trips_as_hex() {
        let a = BakeId::derive("00ff", "{\"format\":\"rgba16f\"}", "leanbake 0.1.0");
        assert_eq!(
            a,
            BakeId::derive("00ff", "{\"format\":\"rgba16f\"}", "leanbake 0.1.0")
        );
        assert_ne!(
            a,
            BakeId::derive("00fe", "{\"format\":\"rgba16f\"}", "leanbake 0.1.0")
        );
        assert_ne!(
            a,
            BakeId::derive("00ff", "{\"format\":\"rgba8\"}", "leanbake 0.1.0")
        );
        assert_ne!(
            a,
            BakeId::derive("00ff", "{\"format\":\"rgba16f\"}", "leanbake 0.2.0")
        );
        // Field boundaries count: moving a character from one field to the next changes it.
        assert_ne!(
            BakeId::derive("ab", "c", "g"),
            BakeId::derive("a", "bc", "g")
        );
        assert_eq!(BakeId::from_hex(&a.to_hex()), Some(a));
        assert_eq!(a.to_hex().len(), 32);
        assert_eq!(BakeId::from_hex("xyz"), None);
        assert_eq!(BakeId::from_hex(&"g".repeat(32)), None);
    }
}
