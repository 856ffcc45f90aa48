//! The collision modes by name: the one spelling that scenes, the command line, the
//! studies and their tables use.

use collide_core::CollisionMode;
use collide_penetration::Penetration;
use collide_predictive::{Predictive, Variant};

/// Which collision mode resolves particles against bodies.
///
/// Written `predictive`, `predictive-paper` or `penetration` in scene files, on the
/// command line and in every table; [`Mode::name`] gives the same text, and so does the
/// built mode's [`CollisionMode::name`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The exact time of impact along the path (the default).
    #[default]
    Predictive,
    /// The paper's eqs. (4)-(7) as printed.
    PredictivePaper,
    /// The push-out baseline, the paper's eq. (3).
    Penetration,
}

impl Mode {
    /// Every mode, in the order the tables list them.
    pub const ALL: [Mode; 3] = [Mode::Predictive, Mode::PredictivePaper, Mode::Penetration];

    /// The mode's name, as scenes and the command line write it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Predictive => "predictive",
            Self::PredictivePaper => "predictive-paper",
            Self::Penetration => "penetration",
        }
    }

    /// The mode itself, with its default options.
    pub fn build(self) -> Box<dyn CollisionMode> {
        match self {
            Self::Predictive => Box::new(Predictive::variant(Variant::Exact)),
            Self::PredictivePaper => Box::new(Predictive::variant(Variant::Paper)),
            Self::Penetration => Box::new(Penetration::default()),
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a collision mode.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown collision mode `{0}` (expected predictive, predictive-paper or penetration)")]
pub struct UnknownMode(pub String);

impl std::str::FromStr for Mode {
    type Err = UnknownMode;
    fn from_str(s: &str) -> Result<Self, UnknownMode> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMode(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_spelling_everywhere() {
        for m in Mode::ALL {
            assert_eq!(m.name().parse::<Mode>(), Ok(m));
            assert_eq!(m.build().name(), m.name());
            assert_eq!(serde_json::to_string(&m).unwrap(), format!("\"{}\"", m.name()));
            assert_eq!(m.to_string(), m.name());
        }
        assert!("predictive-exact".parse::<Mode>().is_err());
    }
}
