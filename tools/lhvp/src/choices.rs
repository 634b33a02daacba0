//! Every method and wakeup a flag or a run file names, parsed in one place:
//! the names are the libraries' own, clap refuses anything else listing
//! them, and `--help` shows them.

use anyhow::{Result, bail};
use clap::ValueEnum;
use clap::builder::PossibleValue;
use lhvp_plan::Method;
use lhvp_runtime::ipc::Wakeup;

/// A planning method, by its command-line name (`Method::ALL`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MethodArg(pub Method);

static METHODS: std::sync::LazyLock<Vec<MethodArg>> =
    std::sync::LazyLock::new(|| Method::ALL.iter().map(|&(_, m)| MethodArg(m)).collect());

impl ValueEnum for MethodArg {
    fn value_variants<'a>() -> &'a [Self] {
        &METHODS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.0.name()))
    }
}

/// How the real-clock tick waits for its deadline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum WakeupArg {
    /// Sleep to the absolute deadline.
    Sleep,
    /// Sleep to 200 µs before it, then busy-poll.
    Spin,
}

impl WakeupArg {
    /// The runtime's wakeup.
    pub fn wakeup(self) -> Wakeup {
        match self {
            Self::Sleep => Wakeup::Sleep,
            Self::Spin => Wakeup::SleepThenSpin { spin_us: 200 },
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sleep => "sleep",
            Self::Spin => "spin",
        }
    }
}

/// `name` as one of `T`'s values, for a key of a file: the error names the
/// key and what is allowed, as clap does for a flag.
pub fn parse<T: ValueEnum>(key: &str, name: &str) -> Result<T> {
    if let Ok(v) = T::from_str(name, false) {
        return Ok(v);
    }
    let allowed: Vec<String> = T::value_variants()
        .iter()
        .filter_map(|v| v.to_possible_value())
        .map(|p| p.get_name().to_string())
        .collect();
    bail!("{key} = \"{name}\": allowed: {}", allowed.join(", "))
}
