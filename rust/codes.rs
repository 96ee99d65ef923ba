//! The small named values the core hands across the binding: each is a `#[repr(u8)]`
//! enum whose discriminants are the codes of the binding's `uint8` arrays, numbered
//! `0, 1, 2, ...` in declaration order, with its names in the same order. The binding
//! exports the names (`_core.REGION_LABEL_NAMES`, ...), and the Python layer derives its
//! tables from them, so each mapping from code to name is written once.

/// Declares a coded enum: `Variant = code => "name"` per line, codes `0, 1, ...` in order
/// (checked at compile time). Gives `ALL` (in code order), `NAMES` (indexed by code),
/// `code()`, `name()`, `from_code()` and `from_name()`.
macro_rules! coded_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $($(#[$vmeta:meta])* $variant:ident = $code:literal => $text:literal,)+
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        #[repr(u8)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $code,)+
        }

        impl $name {
            /// Every value, in code order (`ALL[c].code() == c`).
            pub const ALL: [$name; [$($code),+].len()] = [$($name::$variant),+];
            /// The names, indexed by code.
            pub const NAMES: [&'static str; [$($code),+].len()] = [$($text),+];

            /// The code (the discriminant) of this value, as stored in the `uint8` arrays.
            #[inline]
            pub const fn code(self) -> u8 {
                self as u8
            }

            /// The name of this value (`NAMES[code]`).
            #[inline]
            pub const fn name(self) -> &'static str {
                Self::NAMES[self as usize]
            }

            /// The value of a name, or `None` for a name that is none of `NAMES`.
            pub fn from_name(name: &str) -> Option<$name> {
                Self::NAMES
                    .iter()
                    .position(|&n| n == name)
                    .map(|i| Self::ALL[i])
            }

            /// The value of a code, or `None` for a code that names none.
            #[inline]
            pub const fn from_code(code: u8) -> Option<$name> {
                if (code as usize) < Self::ALL.len() {
                    Some(Self::ALL[code as usize])
                } else {
                    None
                }
            }
        }

        // the codes are 0, 1, 2, ... in declaration order, so `NAMES[code]` is the name
        const _: () = {
            let mut i = 0;
            while i < $name::ALL.len() {
                assert!($name::ALL[i] as usize == i, "codes must be 0, 1, 2, ... in order");
                i += 1;
            }
        };
    };
}

pub(crate) use coded_enum;

#[cfg(test)]
mod tests {
    coded_enum! {
        /// A test enum.
        pub enum Three {
            Zero = 0 => "zero",
            One = 1 => "one",
            Two = 2 => "two",
        }
    }

    #[test]
    fn codes_names_and_round_trips() {
        assert_eq!(Three::ALL, [Three::Zero, Three::One, Three::Two]);
        assert_eq!(Three::NAMES, ["zero", "one", "two"]);
        assert_eq!(Three::Two.code(), 2);
        assert_eq!(Three::One.name(), "one");
        for v in Three::ALL {
            assert_eq!(Three::from_code(v.code()), Some(v));
        }
        assert_eq!(Three::from_code(3), None);
        assert_eq!(Three::from_name("two"), Some(Three::Two));
        assert_eq!(Three::from_name("Two"), None);
        assert_eq!(Three::from_code(u8::MAX), None);
    }
}
