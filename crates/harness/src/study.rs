//! One shape for every study: a configuration with a quick variant, a run, and its files
//! (`STEM.json`, `STEM.md`, and any tables or plots of its own), listed once in
//! [`STUDIES`] so that the command-line tool and `cargo xtask` name the same studies.

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::studies::buoyancy::{self, BuoyancyConfig, BuoyancyStudy};
use crate::studies::cost_accuracy::{self, CostAccuracyConfig, CostAccuracyStudy};
use crate::studies::leakage::{self, LeakageConfig, LeakageStudy};
use crate::studies::stability_modes::{self, StabilityModesConfig, StabilityModesStudy};
use crate::{collide_accuracy, moving_accuracy, sdf_accuracy, stability, table1};

/// What a study may need from where it is run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StudyEnv {
    /// Run the small variant, which takes seconds (the tests run it).
    pub quick: bool,
    /// The directory of the scene files, for the studies that run scenes.
    pub scenes_dir: PathBuf,
}

impl Default for StudyEnv {
    fn default() -> Self {
        Self {
            quick: false,
            scenes_dir: PathBuf::from("scenes"),
        }
    }
}

/// A study's configuration: the full size by default, and a small one.
pub trait StudyConfig: Default {
    /// The small size, which runs in seconds.
    fn quick() -> Self;

    /// The same configuration reading its scene files from `dir`; unchanged for a study
    /// that runs no scene file.
    fn with_scenes(self, _dir: &Path) -> Self {
        self
    }
}

/// A study's result: serialised as `STEM.json`, rendered as `STEM.md`.
pub trait Study: serde::Serialize + Sized {
    /// What the study measures, and how finely.
    type Config: StudyConfig;

    /// The configuration for `env`: the full or the quick size, with its scene directory.
    fn config(env: &StudyEnv) -> Self::Config {
        let config = if env.quick {
            Self::Config::quick()
        } else {
            Self::Config::default()
        };
        config.with_scenes(&env.scenes_dir)
    }

    /// Runs the study.
    ///
    /// # Errors
    /// The study's own (a refused configuration, a scene that does not load, a failed
    /// write).
    fn run(config: &Self::Config) -> Result<Self>;

    /// The Markdown section the documentation quotes.
    fn to_markdown(&self) -> String;

    /// Writes the study's files beyond its JSON and Markdown (plots, CSV) into `dir`;
    /// returns their paths.
    ///
    /// # Errors
    /// A file that cannot be written.
    fn write_extra(&self, _dir: &Path) -> Result<Vec<PathBuf>> {
        Ok(Vec::new())
    }
}

/// A study by name, as the command line and `cargo xtask` list it.
#[derive(Clone, Copy, Debug)]
pub struct StudyEntry {
    /// The command-line name, e.g. `collide-accuracy`.
    pub name: &'static str,
    /// The stem of its result files, e.g. `collide_accuracy`.
    pub stem: &'static str,
    /// The document whose section of the same name quotes its Markdown.
    pub doc: &'static str,
    /// One line on what it measures.
    pub about: &'static str,
    run: fn(&'static str, &StudyEnv, &Path) -> Result<Written>,
}

/// What a study wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Written {
    /// The Markdown section, also written as `STEM.md`.
    pub markdown: String,
    /// Every file written, the JSON and Markdown first.
    pub files: Vec<PathBuf>,
}

impl StudyEntry {
    /// Runs the study for `env` and writes its files into `out` (created if missing).
    ///
    /// # Errors
    /// The study's own errors, and a file that cannot be written.
    pub fn run(&self, env: &StudyEnv, out: &Path) -> Result<Written> {
        (self.run)(self.stem, env, out)
    }
}

fn run_and_write<S: Study>(stem: &str, env: &StudyEnv, out: &Path) -> Result<Written> {
    let study = S::run(&S::config(env))?;
    let markdown = study.to_markdown();
    let (json, md) = (out.join(format!("{stem}.json")), out.join(format!("{stem}.md")));
    scene::io::write_json(&json, &study)?;
    scene::io::write_string(&md, &markdown)?;
    let mut files = vec![json, md];
    files.extend(study.write_extra(out)?);
    Ok(Written { markdown, files })
}

const fn entry<S: Study>(
    name: &'static str,
    stem: &'static str,
    doc: &'static str,
    about: &'static str,
) -> StudyEntry {
    StudyEntry {
        name,
        stem,
        doc,
        about,
        run: run_and_write::<S>,
    }
}

/// Every study, in the order `cargo xtask studies` runs them (Table 1 and the SDF
/// accuracy study first; `cargo xtask studies` runs those from `collide-accuracy` on).
pub static STUDIES: [StudyEntry; 9] = [
    entry::<table1::Table1>(
        "table1",
        "table1",
        "docs/results.md",
        "the paper's Table 1 and its membrane variant",
    ),
    entry::<sdf_accuracy::SdfAccuracy>(
        "sdf-accuracy",
        "sdf_accuracy",
        "docs/accuracy.md",
        "accuracy of generated distance fields",
    ),
    entry::<collide_accuracy::CollideAccuracy>(
        "collide-accuracy",
        "collide_accuracy",
        "docs/results.md",
        "error against time step per shape and collision mode",
    ),
    entry::<moving_accuracy::MovingAccuracy>(
        "moving-accuracy",
        "moving_accuracy",
        "docs/results.md",
        "error against time step per moving body and collision mode",
    ),
    entry::<LeakageStudy>(
        "leakage",
        "leakage",
        "docs/results.md",
        "leaks against time step per collision mode (pipe onto a membrane, cup)",
    ),
    entry::<BuoyancyStudy>(
        "buoyancy",
        "buoyancy",
        "docs/results.md",
        "where dynamic bodies settle against Archimedes, per step (floating boxes, spheres)",
    ),
    entry::<CostAccuracyStudy>(
        "cost-accuracy",
        "cost_accuracy",
        "docs/results.md",
        "wall time against accuracy per collision mode (pipe onto a membrane)",
    ),
    entry::<stability::StabilityStudy>(
        "stability",
        "stability",
        "docs/results.md",
        "the largest stable step per fluid solver on a dam break",
    ),
    entry::<StabilityModesStudy>(
        "stability-modes",
        "stability_modes",
        "docs/results.md",
        "the largest stable step per fluid solver and collision mode",
    ),
];

/// The study named `name`.
pub fn find(name: &str) -> Option<&'static StudyEntry> {
    STUDIES.iter().find(|s| s.name == name)
}

/// The study's result type, its configuration, its run and, if it has any, the writer of
/// its other files: each result's own inherent methods, so the impls cannot drift.
macro_rules! study {
    ($result:ty, $config:ty, $run:path) => {
        impl Study for $result {
            type Config = $config;
            fn run(config: &$config) -> Result<Self> {
                $run(config)
            }
            fn to_markdown(&self) -> String {
                <$result>::to_markdown(self)
            }
        }
    };
    ($result:ty, $config:ty, $run:path, plots) => {
        impl Study for $result {
            type Config = $config;
            fn run(config: &$config) -> Result<Self> {
                $run(config)
            }
            fn to_markdown(&self) -> String {
                <$result>::to_markdown(self)
            }
            fn write_extra(&self, dir: &Path) -> Result<Vec<PathBuf>> {
                self.write_plots(dir)
            }
        }
    };
}

study!(
    sdf_accuracy::SdfAccuracy,
    sdf_accuracy::SdfAccuracyConfig,
    sdf_accuracy::run
);
study!(
    collide_accuracy::CollideAccuracy,
    collide_accuracy::CollideAccuracyConfig,
    collide_accuracy::run,
    plots
);
study!(
    moving_accuracy::MovingAccuracy,
    moving_accuracy::MovingAccuracyConfig,
    moving_accuracy::run
);
study!(LeakageStudy, LeakageConfig, leakage::run, plots);
study!(CostAccuracyStudy, CostAccuracyConfig, cost_accuracy::run, plots);
study!(BuoyancyStudy, BuoyancyConfig, buoyancy::run);
study!(
    stability::StabilityStudy,
    stability::StabilityConfig,
    stability::run
);
study!(StabilityModesStudy, StabilityModesConfig, stability_modes::run);

impl Study for table1::Table1 {
    type Config = table1::Setup;
    fn run(config: &table1::Setup) -> Result<Self> {
        table1::run(config)
    }
    fn to_markdown(&self) -> String {
        table1::Table1::to_markdown(self)
    }
    fn write_extra(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        let csv = dir.join("table1.csv");
        scene::io::write_string(&csv, &self.to_csv())?;
        Ok(vec![csv])
    }
}

impl StudyConfig for table1::Setup {
    fn quick() -> Self {
        // One step per row: the full table takes seconds, so it is its own quick variant.
        Self::default()
    }
}

/// The configurations whose `quick` is an inherent function.
macro_rules! quick {
    ($($config:ty),*) => {
        $(impl StudyConfig for $config {
            fn quick() -> Self {
                <$config>::quick()
            }
        })*
    };
}

quick!(
    sdf_accuracy::SdfAccuracyConfig,
    collide_accuracy::CollideAccuracyConfig,
    moving_accuracy::MovingAccuracyConfig,
    stability::StabilityConfig,
    StabilityModesConfig
);

impl StudyConfig for LeakageConfig {
    fn quick() -> Self {
        LeakageConfig::quick()
    }
    fn with_scenes(self, dir: &Path) -> Self {
        self.with_scenes_dir(dir)
    }
}

impl StudyConfig for BuoyancyConfig {
    fn quick() -> Self {
        BuoyancyConfig::quick()
    }
    fn with_scenes(self, dir: &Path) -> Self {
        self.with_scenes_dir(dir)
    }
}

impl StudyConfig for CostAccuracyConfig {
    fn quick() -> Self {
        CostAccuracyConfig::quick()
    }
    fn with_scenes(self, dir: &Path) -> Self {
        self.with_scenes_dir(dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_stems_are_unique_and_agree() {
        for (i, s) in STUDIES.iter().enumerate() {
            assert_eq!(s.stem, s.name.replace('-', "_"), "{}", s.name);
            assert!(STUDIES[..i].iter().all(|t| t.name != s.name), "{} twice", s.name);
            assert!(std::ptr::eq(find(s.name).unwrap(), s));
        }
        assert!(find("table-1").is_none());
    }
}
