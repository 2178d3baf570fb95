//! One name per value of each option enum ([`Named`]): the command line parses them, the
//! sidecar, the `--json` reports and the bake id write them, so a value is spelled one way
//! everywhere. [`crate::named!`] implements the trait and serde's traits from one table.

/// An enum whose values have one name each.
pub trait Named: Copy + PartialEq + Sized + 'static {
    /// Each value and its name, in the order they are offered to users.
    const NAMES: &'static [(Self, &'static str)];
    /// What the values are, in messages ("storage format").
    const WHAT: &'static str;

    /// This value's name.
    fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(v, _)| *v == self)
            .map(|(_, n)| *n)
            .expect("every value is in its table")
    }

    /// The value of a name.
    fn from_name(name: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .find(|(_, n)| *n == name)
            .map(|(v, _)| *v)
    }

    /// The names, for messages: `a, b or c`.
    fn list() -> String {
        let names: Vec<&str> = Self::NAMES.iter().map(|(_, n)| *n).collect();
        match names.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
            _ => names.concat(),
        }
    }
}

/// Implement [`Named`], and serde's `Serialize` and `Deserialize` by name, for an enum from
/// its one table: `named!(Type, "what", [Type::A => "a", Type::B => "b"]);`.
#[macro_export]
macro_rules! named {
    ($ty:ty, $what:literal, [$($value:expr => $name:literal),+ $(,)?]) => {
        impl $crate::names::Named for $ty {
            const NAMES: &'static [(Self, &'static str)] = &[$(($value, $name)),+];
            const WHAT: &'static str = $what;
        }

        impl ::serde::Serialize for $ty {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> ::std::result::Result<S::Ok, S::Error> {
                s.serialize_str($crate::names::Named::name(*self))
            }
        }

        impl<'de> ::serde::Deserialize<'de> for $ty {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> ::std::result::Result<Self, D::Error> {
                use $crate::names::Named;
                let name = <::std::string::String as ::serde::Deserialize>::deserialize(d)?;
                Self::from_name(&name).ok_or_else(|| {
                    ::serde::de::Error::custom(format!(
                        "unknown {} '{name}' (expected {})",
                        Self::WHAT,
                        Self::list()
                    ))
                })
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::Named;
    use crate::mip::{EdgeMode, Precision};
    use crate::normal::YConvention;
    use crate::storage::StorageFormat;

    fn round_trips<T: Named + std::fmt::Debug + serde::Serialize + serde::de::DeserializeOwned>(
        all: &[T],
    ) {
        assert_eq!(T::NAMES.len(), all.len(), "{}: one name per value", T::WHAT);
        for &v in all {
            let n = v.name();
            assert_eq!(T::from_name(n), Some(v));
            assert_eq!(serde_json::to_string(&v).unwrap(), format!("\"{n}\""));
            assert_eq!(serde_json::from_str::<T>(&format!("\"{n}\"")).unwrap(), v);
        }
        let e = serde_json::from_str::<T>("\"nonesuch\"").unwrap_err();
        assert!(e.to_string().contains(T::WHAT), "{e}");
    }

    #[test]
    fn every_value_has_one_name_that_serde_and_parsing_share() {
        round_trips(&StorageFormat::ALL);
        round_trips(&[EdgeMode::Wrap, EdgeMode::Clamp]);
        round_trips(&[Precision::F32, Precision::F64]);
        round_trips(&[YConvention::YUp, YConvention::YDown]);
        assert_eq!(StorageFormat::list(), "rgba16f, rgba32f, rgba16 or rgba8");
    }
}
