//! Checkpoints: everything needed to continue a run exactly, in `checkpoint.json`.
//!
//! The random streams are keyed by generation, individual and operator, so a run's whole
//! future is fixed by its resolved config, its generation counter, its population (with
//! each member's id and flight result) and its id counter. A checkpoint holds those, the
//! history so far and the best member seen, under a one-line header:
//!
//! ```text
//! immunooptidrone-checkpoint 1 <FNV-1a 64 of the body, hex>
//! {"config": "...", "generation": 12, ...}
//! ```
//!
//! A checkpoint whose header, format version or checksum is wrong (corrupt or truncated),
//! or whose config differs from the run's `config.toml` (other than the generation count),
//! is refused whole, never half-loaded.

use serde::{Deserialize, Serialize};

use super::driver::{HistoryRow, RunState};
use super::output::RunDir;
use super::timings::TimingRow;
use super::{RunConfig, RunError};
use crate::algo::{Member, Population};
use crate::eval::Evaluation;
use crate::genome::kexpr::{format_chromosome, parse_chromosome};
use crate::layout::DroneResult;
use crate::world::World;

/// The checkpoint's file name in a run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.json";
/// The first word of the header.
pub const MAGIC: &str = "immunooptidrone-checkpoint";
/// The format version written and accepted.
pub const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct SavedMember {
    id: u64,
    chromosome: String,
    result: DroneResult,
}

#[derive(Serialize, Deserialize)]
struct Body {
    config: String,
    generation: u64,
    next_id: u64,
    population: Vec<SavedMember>,
    best_ever: SavedMember,
    history: Vec<HistoryRow>,
    evaluations: u64,
    node_evaluations: u64,
    #[serde(default)]
    timings: Vec<TimingRow>,
}

/// FNV-1a, 64 bits.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The config as compared between a checkpoint and a run: everything but the count of
/// generations, which `--resume --generations M` may change.
fn identity(cfg: &RunConfig) -> String {
    RunConfig {
        generations: 0,
        ..cfg.clone()
    }
    .to_toml()
}

fn save_member(m: &Member) -> SavedMember {
    SavedMember {
        id: m.id,
        chromosome: format_chromosome(&m.chromosome),
        result: m.eval.result,
    }
}

/// The checkpoint's bytes for a run's state.
pub fn encode(cfg: &RunConfig, state: &RunState) -> Vec<u8> {
    let body = Body {
        config: identity(cfg),
        generation: state.generation,
        next_id: state.population.next_id,
        population: (0..state.population.len())
            .map(|i| save_member(&state.population.member(i)))
            .collect(),
        best_ever: save_member(&state.best_ever),
        history: state.history.clone(),
        evaluations: state.evaluations,
        node_evaluations: state.node_evaluations,
        timings: state.timings.clone(),
    };
    let json = serde_json::to_vec(&body).expect("a checkpoint always serialises");
    let mut out = format!("{MAGIC} {VERSION} {:016x}\n", fnv1a(&json)).into_bytes();
    out.extend_from_slice(&json);
    out.push(b'\n');
    out
}

/// Writes the checkpoint atomically.
pub fn save(dir: &RunDir, cfg: &RunConfig, state: &RunState) -> Result<(), RunError> {
    dir.write(CHECKPOINT_FILE, &encode(cfg, state))
}

fn refuse(path: &str, why: impl std::fmt::Display) -> RunError {
    RunError::Checkpoint(format!("refusing checkpoint {path}: {why}"))
}

/// Reads a checkpoint for `cfg` in `world`, checking everything before using anything.
pub fn decode(
    bytes: &[u8],
    path: &str,
    cfg: &RunConfig,
    world: &World,
) -> Result<RunState, RunError> {
    let nl = bytes
        .iter()
        .position(|&b| b == b'\n')
        .ok_or_else(|| refuse(path, "it is truncated or not a checkpoint (no header line)"))?;
    let header =
        std::str::from_utf8(&bytes[..nl]).map_err(|_| refuse(path, "its header is not text"))?;
    let words: Vec<&str> = header.split(' ').collect();
    if words.len() != 3 || words[0] != MAGIC {
        return Err(refuse(path, "it is not an immunooptidrone checkpoint"));
    }
    if words[1] != VERSION.to_string() {
        return Err(refuse(
            path,
            format!(
                "it has format version {}, this build reads version {VERSION}",
                words[1]
            ),
        ));
    }
    let body = bytes[nl + 1..]
        .strip_suffix(b"\n")
        .unwrap_or(&bytes[nl + 1..]);
    if format!("{:016x}", fnv1a(body)) != words[2] {
        return Err(refuse(
            path,
            "its checksum does not match: it is corrupt or truncated",
        ));
    }
    let b: Body = serde_json::from_slice(body)
        .map_err(|e| refuse(path, format!("its body is malformed: {e}")))?;
    if b.config != identity(cfg) {
        return Err(refuse(
            path,
            "it was written for a different config than the run directory's config.toml",
        ));
    }
    if b.generation > cfg.generations {
        return Err(refuse(
            path,
            format!(
                "it is at generation {}, beyond the {} generations asked for",
                b.generation, cfg.generations
            ),
        ));
    }
    if b.history.len() as u64 != b.generation + 1 || b.population.is_empty() {
        return Err(refuse(path, "its history and generation disagree"));
    }
    let load = |m: SavedMember| -> Result<Member, RunError> {
        let chromosome = parse_chromosome(&m.chromosome, cfg.head).map_err(|e| refuse(path, e))?;
        if chromosome.shape() != cfg.shape() {
            return Err(refuse(
                path,
                "a chromosome does not have the config's shape",
            ));
        }
        let eval = Evaluation::of(world, &chromosome, m.result);
        Ok(Member {
            id: m.id,
            chromosome,
            eval,
        })
    };
    let members = b
        .population
        .into_iter()
        .map(load)
        .collect::<Result<Vec<_>, _>>()?;
    let best_ever = load(b.best_ever)?;
    Ok(RunState {
        generation: b.generation,
        population: Population::from_members(cfg.shape(), &members, b.next_id),
        history: b.history,
        best_ever,
        evaluations: b.evaluations,
        node_evaluations: b.node_evaluations,
        timings: b.timings,
    })
}

/// Loads the checkpoint of a run directory.
pub fn load(dir: &RunDir, cfg: &RunConfig, world: &World) -> Result<RunState, RunError> {
    let p = dir.file(CHECKPOINT_FILE);
    let path = p.display().to_string();
    let bytes = std::fs::read(&p)
        .map_err(|e| RunError::Checkpoint(format!("cannot read checkpoint {path}: {e}")))?;
    decode(&bytes, &path, cfg, world)
}
