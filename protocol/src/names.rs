//! Enums whose variants each have one name, the same on the wire, in keys and on the command
//! line: [`named_enum!`](crate::named_enum) declares one with its names side by side.

/// Declares an enum whose variants each have one name, with `ALL` (every variant, in order),
/// `as_str`, `Display`, `FromStr`, and an error for an unknown name that lists the known ones.
///
/// ```
/// mobileuse_protocol::named_enum! {
///     /// How a light is.
///     #[derive(Debug, Clone, Copy, PartialEq, Eq)]
///     pub enum Light, UnknownLight "light" {
///         On => "on",
///         /// Not on.
///         Off => "off",
///     }
/// }
/// assert_eq!("off".parse::<Light>(), Ok(Light::Off));
/// assert_eq!(Light::ALL, [Light::On, Light::Off]);
/// assert_eq!(
///     "dim".parse::<Light>().unwrap_err().to_string(),
///     "unknown light \"dim\"; known: on, off"
/// );
/// ```
#[macro_export]
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        pub enum $ty:ident, $unknown:ident $what:literal {
            $($(#[$vmeta:meta])* $variant:ident => $name:expr),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        pub enum $ty {
            $($(#[$vmeta])* $variant),+
        }

        impl $ty {
            /// Every variant, in declaration order.
            pub const ALL: [$ty; [$($ty::$variant),+].len()] = [$($ty::$variant),+];

            /// The variant's name.
            pub fn as_str(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        #[doc = concat!("A name that is not a known ", $what, ".")]
        #[derive(Debug, Clone, PartialEq, Eq)]
        pub struct $unknown(pub String);

        impl ::std::fmt::Display for $unknown {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                let known: &[&str] = &[$($name),+];
                write!(f, "unknown {} {:?}; known: {}", $what, self.0, known.join(", "))
            }
        }

        impl ::std::error::Error for $unknown {}

        impl ::std::str::FromStr for $ty {
            type Err = $unknown;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                $ty::ALL
                    .into_iter()
                    .find(|v| v.as_str() == s)
                    .ok_or_else(|| $unknown(s.to_owned()))
            }
        }
    };
}
