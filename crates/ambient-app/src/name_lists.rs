//! Value lists for clap: every option that takes one of a fixed set of names (models, mappings,
//! formats) lists them in `--help` and in shell completions, and rejects anything else up front.

use clap::builder::{PossibleValuesParser, TypedValueParser};

/// Parses one of `names` with `T`'s `FromStr` (the names are the ones `FromStr` accepts).
pub fn names<T>(names: &'static [&'static str]) -> impl TypedValueParser<Value = T>
where
    T: std::str::FromStr + Clone + Send + Sync + 'static,
    T::Err: std::error::Error + Send + Sync + 'static,
{
    PossibleValuesParser::new(names).try_map(|s| s.parse::<T>())
}
