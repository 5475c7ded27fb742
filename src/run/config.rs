//! Run configs: TOML files with unknown keys rejected, overridden by command-line flags,
//! and written back fully resolved into every run directory.
//!
//! ```toml
//! algorithm = "gep"        # or "clonal", "clonalg"
//! seed = 1
//! generations = 50
//! # max_evaluations = 5000 # stop once this many drones have flown (optional)
//! pSize = 30               # population size
//! nGenes = 30
//! hLength = 5
//!
//! [gep]                    # Table 2's parameters
//! mRate = 0.02
//! rOp = "two-point"        # or "one-point"
//! rRate = 1.0
//! tOp = "gene"             # or "root"
//! tRate = 0.01
//!
//! [clonal]                 # Table 3's parameters
//! portion = 4
//! mFactor = 12             # equation 6's mRate
//! cRate = 0.1
//! mutation_units = "probability"   # or "percent": equation 6's value / 100
//!
//! [clonalg]                # CLONALG (de Castro and Von Zuben 2002)
//! n = 10                   # antibodies selected
//! beta = 1.0               # clone factor: rank i gets round(beta · pSize / i)
//! rho = 3.0                # hypermutation rate exp(−rho · f*)
//! d = 3                    # replaced by random antibodies (receptor editing)
//!
//! [scenario]               # see world::ScenarioConfig
//! landscape = "sar"
//!
//! [fitness]                # equation 4's weights (default: the paper's for a target,
//! dWeight = 10.0           # the distance term alone for a highest/lowest goal)
//! ```
//!
//! Relative landscape paths in a file are relative to that file's folder.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::algo::clonal::ClonalConfig;
use crate::algo::clonalg::ClonalgConfig;
use crate::algo::gep::GepConfig;
use crate::algo::operators::Alphabet;
use crate::genome::Shape;
use crate::world::{ScenarioConfig, ScenarioSets, Source, Weights};

/// Largest population a config may ask for.
pub const MAX_POPULATION: usize = 10_000_000;
/// Most alleles a population may hold in all (pSize × nGenes × gene length): about 8 GiB
/// of host memory for the chromosomes.
pub const MAX_TOTAL_ALLELES: u64 = 1 << 30;
/// Most generations a config may ask for.
pub const MAX_GENERATIONS: u64 = 10_000_000;

/// Which algorithm a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AlgorithmKind {
    /// Canonical GEP (sections IV–V).
    Gep,
    /// ImmunoOptiDrone's clonal selection (sections VI–VIII).
    Clonal,
    /// de Castro and Von Zuben's CLONALG (2002), beyond the paper.
    Clonalg,
}

impl AlgorithmKind {
    /// The name in configs and summaries.
    pub fn name(self) -> &'static str {
        match self {
            AlgorithmKind::Gep => "gep",
            AlgorithmKind::Clonal => "clonal",
            AlgorithmKind::Clonalg => "clonalg",
        }
    }
}

impl crate::names::Named for AlgorithmKind {
    const WHAT: &'static str = "algorithm";
    const ALL: &'static [AlgorithmKind] = &[
        AlgorithmKind::Gep,
        AlgorithmKind::Clonal,
        AlgorithmKind::Clonalg,
    ];
    fn name(self) -> &'static str {
        AlgorithmKind::name(self)
    }
}

crate::by_name!(AlgorithmKind);

/// Which row of the paper a config reproduces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperRow {
    /// 2 or 3.
    pub table: u8,
    /// The test number in that table.
    pub test: u8,
}

/// A whole run's configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// The algorithm.
    pub algorithm: AlgorithmKind,
    /// The seed every random draw comes from.
    pub seed: u64,
    /// Generations after the initial population.
    pub generations: u64,
    /// Stop once this many drones have been flown (checked after each generation, which
    /// completes; the initial population counts); none: no limit.
    pub max_evaluations: Option<u64>,
    /// Population size (`pSize`).
    #[serde(rename = "pSize", alias = "population")]
    pub population: usize,
    /// Genes per chromosome (`nGenes`).
    #[serde(rename = "nGenes")]
    pub genes: usize,
    /// Head length (`hLength`).
    #[serde(rename = "hLength")]
    pub head: usize,
    /// The paper's row this config reproduces, if any.
    pub paper: Option<PaperRow>,
    /// How random alleles are drawn.
    pub genome: Alphabet,
    /// GEP's settings.
    pub gep: GepConfig,
    /// Clonal selection's settings.
    pub clonal: ClonalConfig,
    /// CLONALG's settings.
    pub clonalg: ClonalgConfig,
    /// The scenario.
    pub scenario: ScenarioConfig,
    /// The training and test sets of scenarios on the scenario's map (left out of the
    /// TOML when none is given, so that a config without them reads as before).
    #[serde(skip_serializing_if = "ScenarioSets::is_empty")]
    pub scenarios: ScenarioSets,
    /// Equation 4's weights; none: the goal's defaults ([`Weights::for_goal`]).
    pub fitness: Option<Weights>,
    /// The island model: one population unless `count` > 1 (left out of the TOML then,
    /// so that a single-population config reads as before).
    #[serde(skip_serializing_if = "IslandsConfig::is_single")]
    pub islands: IslandsConfig,
}

/// Where each island's emigrants go.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Topology {
    /// To the next island only (the last sends to the first).
    #[default]
    Ring,
    /// To every other island.
    All,
    /// To one other island, drawn from the run's seed at every migration.
    Random,
}

impl Topology {
    /// The name in configs.
    pub fn name(self) -> &'static str {
        match self {
            Topology::Ring => "ring",
            Topology::All => "all",
            Topology::Random => "random",
        }
    }
}

impl crate::names::Named for Topology {
    const WHAT: &'static str = "topology";
    const ALL: &'static [Topology] = &[Topology::Ring, Topology::All, Topology::Random];
    fn name(self) -> &'static str {
        Topology::name(self)
    }
}

crate::by_name!(Topology);

/// The `[islands]` table: `count` populations of `pSize` each, stepped in lockstep, that
/// send copies of their best `migrants` along `topology` after every
/// `migration_interval` generations.
///
/// ```toml
/// [islands]
/// count = 4
/// migration_interval = 10   # 0: no migration
/// migrants = 2
/// topology = "ring"         # or "all", "random"
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IslandsConfig {
    /// Islands.
    pub count: usize,
    /// Generations between migrations (after generations K, 2K, …); 0: none.
    pub migration_interval: u64,
    /// Emigrants per island and migration: copies of its best.
    pub migrants: usize,
    /// Where they go.
    pub topology: Topology,
}

/// Most islands a config may ask for.
pub const MAX_ISLANDS: usize = 4096;

impl Default for IslandsConfig {
    fn default() -> Self {
        IslandsConfig {
            count: 1,
            migration_interval: 10,
            migrants: 2,
            topology: Topology::Ring,
        }
    }
}

impl IslandsConfig {
    /// Whether this is the default single population.
    pub fn is_single(&self) -> bool {
        *self == IslandsConfig::default()
    }
}

impl Default for RunConfig {
    /// The default experiment: Table 2, Test 6 on the default terrain.
    fn default() -> Self {
        RunConfig {
            algorithm: AlgorithmKind::Gep,
            seed: 1,
            generations: 50,
            max_evaluations: None,
            population: 30,
            genes: 30,
            head: 5,
            paper: Some(PaperRow { table: 2, test: 6 }),
            genome: Alphabet::default(),
            gep: GepConfig::default(),
            clonal: ClonalConfig::default(),
            clonalg: ClonalgConfig::default(),
            scenario: ScenarioConfig::default(),
            scenarios: ScenarioSets::default(),
            fitness: None,
            islands: IslandsConfig::default(),
        }
    }
}

/// The most bytes of a config file read ([`RunConfig::load`]): 16 MiB. A config is a few
/// kilobytes of TOML; anything larger (`/dev/zero`, a map given as a config) is refused
/// in one line before it fills the memory.
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

/// Why a config is unusable.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
    /// TOML syntax, a wrong type or an unknown key.
    #[error("invalid config {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// Where and what, in one line.
        message: String,
    },
    /// A value out of range.
    #[error("invalid config{}: {message}", .path.as_ref().map(|p| format!(" {p}")).unwrap_or_default())]
    Invalid {
        /// The file, if the config came from one.
        path: Option<String>,
        /// What is wrong.
        message: String,
    },
}

/// One line from a TOML error: `line L, column C: message`.
fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!("line {line}, column {col}: {msg}")
        }
        None => msg,
    }
}

impl RunConfig {
    /// Parses TOML text; `path` names it in messages and anchors relative landscape paths.
    pub fn from_toml(text: &str, path: Option<&Path>) -> Result<RunConfig, ConfigError> {
        let name = path.map_or_else(|| "<text>".to_string(), |p| p.display().to_string());
        let mut cfg: RunConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: name.clone(),
            message: toml_message(text, &e),
        })?;
        if let (Some(dir), Ok(Source::Png(p) | Source::Csv(p) | Source::GeoTiff(p))) = (
            path.and_then(Path::parent),
            Source::parse(&cfg.scenario.landscape),
        ) {
            if p.is_relative() && !dir.as_os_str().is_empty() {
                cfg.scenario.landscape = dir.join(p).display().to_string();
            }
        }
        cfg.validate().map_err(|message| ConfigError::Invalid {
            path: Some(name),
            message,
        })?;
        Ok(cfg)
    }

    /// Reads a TOML file.
    pub fn load(path: &Path) -> Result<RunConfig, ConfigError> {
        use std::io::Read as _;
        let failed = |source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        };
        let mut text = String::new();
        std::fs::File::open(path)
            .map_err(failed)?
            .take(MAX_CONFIG_BYTES + 1)
            .read_to_string(&mut text)
            .map_err(failed)?;
        if text.len() as u64 > MAX_CONFIG_BYTES {
            return Err(failed(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "larger than {} MiB, which no config is (a config is a small TOML file)",
                    MAX_CONFIG_BYTES >> 20
                ),
            )));
        }
        Self::from_toml(&text, Some(path))
    }

    /// Checks every value that can be checked without building the world.
    pub fn validate(&self) -> Result<(), String> {
        if self.population == 0 || self.population > MAX_POPULATION {
            return Err(format!(
                "pSize = {} is out of range: the population must be 1 to {MAX_POPULATION}",
                self.population
            ));
        }
        if self.generations > MAX_GENERATIONS {
            return Err(format!(
                "generations = {} exceeds the limit of {MAX_GENERATIONS}",
                self.generations
            ));
        }
        let shape = Shape::new(self.genes, self.head).map_err(|e| e.to_string())?;
        let total = self.population as u64 * shape.len() as u64;
        if total > MAX_TOTAL_ALLELES {
            return Err(format!(
                "pSize × nGenes × gene length = {} × {} × {} = {total} alleles exceeds the limit of {MAX_TOTAL_ALLELES}",
                self.population,
                self.genes,
                shape.gene_len()
            ));
        }
        let islands = self.islands.count;
        if islands == 0 || islands > MAX_ISLANDS {
            return Err(format!(
                "islands count = {islands} is out of range: it must be 1 to {MAX_ISLANDS}"
            ));
        }
        if islands as u64 * total > MAX_TOTAL_ALLELES {
            return Err(format!(
                "{islands} islands × {total} alleles exceeds the limit of {MAX_TOTAL_ALLELES} alleles"
            ));
        }
        if self.islands.migrants > MAX_POPULATION {
            return Err(format!(
                "migrants = {} is out of range: it must be 0 to {MAX_POPULATION}",
                self.islands.migrants
            ));
        }
        self.genome.validate()?;
        self.gep.validate()?;
        self.scenarios.validate()?;
        match self.algorithm {
            AlgorithmKind::Gep => {}
            AlgorithmKind::Clonal => self.clonal.validate(self.population)?,
            AlgorithmKind::Clonalg => self.clonalg.validate(self.population)?,
        }
        if self.max_evaluations == Some(0) {
            return Err("max_evaluations = 0 must be at least 1".into());
        }
        if self.max_evaluations.is_some() && self.islands.count > 1 {
            return Err(format!(
                "max_evaluations is for a single population; an island run ({} islands) stops at its generation count",
                self.islands.count
            ));
        }
        Ok(())
    }

    /// The chromosome shape.
    pub fn shape(&self) -> Shape {
        Shape::new(self.genes, self.head).expect("validated")
    }

    /// The algorithm's default for physical constraints: on for GEP, off for clonal
    /// selection and CLONALG (as for Table 3).
    pub fn default_constraints(&self) -> bool {
        self.algorithm == AlgorithmKind::Gep
    }

    /// Whether this config's drones fly with physical constraints: the scenario's
    /// `physical_constraints`, or the algorithm's default.
    pub fn constraints(&self) -> bool {
        self.scenario
            .physical_constraints
            .unwrap_or_else(|| self.default_constraints())
    }

    /// The world this config's drones fly in: its scenario, the algorithm's default
    /// constraints and the weights of equation 4. A config with scenario sets has them
    /// resolved here too ([`RunConfig::scenario_set`]), so that a set the map cannot hold
    /// is refused in one line wherever the config's world is built.
    pub fn world(&self) -> Result<crate::world::World, crate::world::WorldError> {
        let world = crate::world::World::build(
            &self.scenario,
            self.default_constraints(),
            self.weights()?,
        )?;
        if !self.scenarios.is_empty() {
            self.scenario_set(&world)?;
        }
        Ok(world)
    }

    /// Equation 4's weights: the config's, or the defaults for the scenario's goal.
    pub fn weights(&self) -> Result<Weights, crate::world::WorldError> {
        match self.fitness {
            Some(w) => Ok(w),
            None => Ok(Weights::for_goal(
                self.scenario.resolved()?.goal.expect("resolved"),
            )),
        }
    }

    /// The config as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a config always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let c = RunConfig::default();
        let back = RunConfig::from_toml(&c.to_toml(), None).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn bad_configs_get_one_line() {
        for (text, needle) in [
            ("pSize = 0", "pSize = 0"),
            ("hLength = 0", "head length 0"),
            ("nGenes = 0", "number of genes 0"),
            ("[gep]\nmRate = 1.5", "mRate = 1.5"),
            ("[gep]\nrRate = -0.1", "rRate = -0.1"),
            ("colour = 3", "unknown field `colour`"),
            ("[scenario]\nlifespn = 3", "unknown field `lifespn`"),
            ("pSize = \"thirty\"", "line 1, column 9"),
            ("seed = 1\ngenerations = -5", "line 2"),
            (
                "algorithm = \"clonal\"\n[clonal]\nportion = 0",
                "portion = 0",
            ),
            ("[gep]\nrOp = \"three-point\"", "three-point"),
            (
                "algorithm = \"clonalg\"\n[clonalg]\nn = 0",
                "[clonalg] n = 0",
            ),
            (
                "algorithm = \"clonalg\"\n[clonalg]\nrho = -1",
                "[clonalg] rho = -1",
            ),
            ("[clonalg]\nsigma = 1", "unknown field `sigma`"),
            ("max_evaluations = 0", "max_evaluations = 0"),
            (
                "max_evaluations = 100\n[islands]\ncount = 2",
                "max_evaluations is for a single population",
            ),
            (
                "[clonal]\nmutation_units = \"percentage\"",
                "unknown variant `percentage`, expected `probability` or `percent`",
            ),
        ] {
            let e = RunConfig::from_toml(text, None).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn a_huge_weight_is_named_in_a_short_line() {
        for (w, shown) in [("-1e308", "-1e308"), ("1e300", "1e300"), ("2e6", "2000000")] {
            let text = format!("[fitness]\ndWeight = {w}\nhWeight = 1\npWeight = 1\ncWeight = 1");
            let c = RunConfig::from_toml(&text, None).unwrap();
            let e = c.world().unwrap_err().to_string();
            assert!(
                e.contains(&format!("dWeight = {shown} is out of range")),
                "{e}"
            );
            assert!(e.len() < 160, "{e}");
        }
    }

    #[test]
    fn a_pair_of_the_wrong_length_is_refused() {
        for (text, needle) in [
            (
                "[scenario]\nstart = [100, 120, 999]",
                "line 2, column 9: scenario.start must be [x, y], 2 numbers; got 3 values",
            ),
            (
                "[scenario]\ntarget = [5.0]",
                "scenario.target must be [x, y], 2 numbers; got 1 value",
            ),
            (
                "[scenario]\nlandscape = \"sar\"\nextent = []",
                "scenario.extent must be [x, y], 2 numbers; got 0 values",
            ),
            (
                "[scenario.mover]\ncenter = [1, 2, 3]\nradius = 5\nspeed = 1",
                "scenario.mover.center must be [x, y], 2 numbers; got 3 values",
            ),
        ] {
            let e = RunConfig::from_toml(text, None).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
        let c = RunConfig::from_toml("[scenario]\nstart = [100, 120.5]", None).unwrap();
        assert_eq!(c.scenario.start, Some([100.0, 120.5]));
    }

    #[test]
    fn paper_keys_are_accepted() {
        let c = RunConfig::from_toml(
            "pSize = 20\nnGenes = 20\nhLength = 6\nalgorithm = \"clonal\"\n[clonal]\nportion = 5\nmRate = 14\ncRate = 0.3\n[gep]\nrOp = \"One Point\"\ntOp = \"Root\"",
            None,
        )
        .unwrap();
        assert_eq!(c.population, 20);
        assert_eq!(c.clonal.m_factor, 14.0);
        assert_eq!(
            c.gep.recombination,
            crate::algo::operators::Recombination::OnePoint
        );
    }
}
