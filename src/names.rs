//! The names of the choices configs and flags make (an algorithm, a topology, a goal, a
//! backend, …): each such enum lists its values and their names once ([`Named`]), and its
//! `FromStr` reads them through [`parse`]. The command line builds its value parsers from
//! the same lists, so the layers that own the enums need no command-line crate.

/// An enum chosen by name.
pub trait Named: Copy + Sized + 'static {
    /// What the value is, for messages (`algorithm`, `topology`).
    const WHAT: &'static str;
    /// Every value, in the order the help lists them.
    const ALL: &'static [Self];
    /// The value's name.
    fn name(self) -> &'static str;
}

/// The value named `text`, or a line naming the choices.
pub fn parse<T: Named>(text: &str) -> Result<T, String> {
    T::ALL
        .iter()
        .copied()
        .find(|v| v.name() == text)
        .ok_or_else(|| {
            let names: Vec<&str> = T::ALL.iter().map(|v| v.name()).collect();
            format!(
                "unknown {} '{text}' (expected one of: {})",
                T::WHAT,
                names.join(", ")
            )
        })
}

/// Implements `FromStr` and `Display` by a [`Named`] enum's names.
#[macro_export]
#[doc(hidden)]
macro_rules! by_name {
    ($t:ty) => {
        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                $crate::names::parse(s)
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::names::Named::name(*self))
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Fruit {
        Apple,
        Pear,
    }

    impl Named for Fruit {
        const WHAT: &'static str = "fruit";
        const ALL: &'static [Fruit] = &[Fruit::Apple, Fruit::Pear];
        fn name(self) -> &'static str {
            match self {
                Fruit::Apple => "apple",
                Fruit::Pear => "pear",
            }
        }
    }

    crate::by_name!(Fruit);

    #[test]
    fn names_read_back_and_refusals_list_the_choices() {
        assert_eq!("pear".parse::<Fruit>(), Ok(Fruit::Pear));
        assert_eq!(Fruit::Apple.to_string(), "apple");
        assert_eq!(
            "plum".parse::<Fruit>().unwrap_err(),
            "unknown fruit 'plum' (expected one of: apple, pear)"
        );
    }
}
