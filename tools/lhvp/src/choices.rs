//! Every choice a flag or a run file names — method, wakeup, weighting,
//! sampler, schedule, experiment — parsed in one place: the names are the
//! libraries' own, clap refuses anything else listing them, and `--help`
//! shows them. (A layout is a scene: a file or a built-in name, so it is
//! not a closed list.)

use clap::ValueEnum;
use clap::builder::PossibleValue;
use lhvp_eval::experiments::Experiment;
use lhvp_exec::Schedule;
use lhvp_plan::{IgWeighting, Method, Sampler};
use lhvp_runtime::ipc::Wakeup;

/// A `clap::ValueEnum` over a library's own enum: its values are `all`'s,
/// each by `name`.
macro_rules! choice {
    ($(#[$doc:meta])* $arg:ident($ty:ty), $all:expr, $name:expr) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub struct $arg(pub $ty);

        impl ValueEnum for $arg {
            fn value_variants<'a>() -> &'a [Self] {
                static ALL: std::sync::LazyLock<Vec<$arg>> =
                    std::sync::LazyLock::new(|| $all.into_iter().map($arg).collect());
                &ALL
            }

            fn to_possible_value(&self) -> Option<PossibleValue> {
                let name: fn($ty) -> &'static str = $name;
                Some(PossibleValue::new(name(self.0)))
            }
        }

        impl $arg {
            /// A flag's parser straight to the library's value (the
            /// values still shown in `--help`).
            #[allow(dead_code)]
            pub fn parser() -> clap::builder::MapValueParser<
                clap::builder::EnumValueParser<$arg>,
                fn($arg) -> $ty,
            > {
                use clap::builder::TypedValueParser;
                clap::builder::EnumValueParser::<$arg>::new().map(|a: $arg| a.0)
            }
        }
    };
}

choice!(
    /// A planning method, by its command-line name (`Method::ALL`).
    MethodArg(Method),
    Method::ALL.map(|(_, m)| m),
    |m| m.name()
);

choice!(
    /// How the gain weighs what a view sees (`IgWeighting::ALL`).
    WeightingArg(IgWeighting),
    IgWeighting::ALL,
    |w| w.name()
);

choice!(
    /// How candidates are drawn (`Sampler::ALL`).
    SamplerArg(Sampler),
    Sampler::ALL,
    |s| s.name()
);

choice!(
    /// When each view is planned (`Schedule::ALL`).
    ScheduleArg(Schedule),
    Schedule::ALL,
    |s| s.name()
);

choice!(
    /// One of the paper's experiments (`Experiment::ALL`).
    ExperimentArg(Experiment),
    Experiment::ALL.map(|(_, e)| e),
    |e| {
        Experiment::ALL
            .iter()
            .find(|(_, x)| *x == e)
            .map_or("?", |(n, _)| n)
    }
);

choice!(
    /// How the real-clock tick waits for its deadline (`Wakeup::ALL`):
    /// sleep to the absolute deadline, or spin (sleep to 200 µs before it,
    /// then busy-poll).
    WakeupArg(Wakeup),
    Wakeup::ALL.map(|(_, w)| w),
    |w| w.name()
);

impl WakeupArg {
    /// The runtime's wakeup.
    pub fn wakeup(self) -> Wakeup {
        self.0
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        self.0.name()
    }
}
