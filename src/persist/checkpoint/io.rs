//! Reading and writing whole checkpoints: to and from streams, bytes and a run
//! directory's `checkpoint.zst` (written atomically), for one population or an island
//! run. Each read checks everything (framing, format version, checksum, records, config,
//! landscape) before using anything, and a refusal is one line naming the file.

use std::io::{self, BufRead, BufReader, Read, Seek, SeekFrom, Write};

use super::body::{check_count, check_islands_agree, read_body, write_body};
use super::frame::{
    check_trailer, header_version, open_body, read_up_to, write_framed, Failure, CHECKPOINT_FILE,
};
use super::legacy::{check_version, refuse_v1, v1_in};
use crate::persist::dir::RunDir;
use crate::persist::ledger::Marks;
use crate::run::config::RunConfig;
use crate::run::driver::RunState;
use crate::run::timings::TimingRows;
use crate::run::RunError;
use crate::world::World;

/// Streams the checkpoint of a run's state to `w`.
pub fn write_to(
    w: &mut dyn Write,
    cfg: &RunConfig,
    world: &World,
    state: &RunState,
) -> io::Result<()> {
    write_islands_to(w, cfg, world, &[state], &state.timings, None)
}

/// Streams the checkpoint of an island run (or, with one island, of a single
/// population) to `w`: each island's state, the run's timing rows, and where the run
/// directory's appended files stand (`marks`, where the checkpoint is a run directory's).
pub fn write_islands_to(
    w: &mut dyn Write,
    cfg: &RunConfig,
    world: &World,
    islands: &[&RunState],
    timings: &TimingRows,
    marks: Option<Marks>,
) -> io::Result<()> {
    write_framed(w, |z, records| {
        write_body(z, records, cfg, world, islands, timings, marks)
    })
}

/// The checkpoint's bytes for a run's state (for tests and fuzz seeds; [`save`] streams).
pub fn encode(cfg: &RunConfig, world: &World, state: &RunState) -> Vec<u8> {
    let mut out = Vec::new();
    write_to(&mut out, cfg, world, state).expect("writing to memory does not fail");
    out
}

/// Writes the checkpoint of an island run atomically, streaming it to disk, with where
/// the run directory's appended files stand (`marks`); the first to land completes a new
/// run's directory ([`RunDir::write_checkpoint_with`]).
pub fn save_islands(
    dir: &RunDir,
    cfg: &RunConfig,
    world: &World,
    islands: &[&RunState],
    timings: &TimingRows,
    marks: Option<Marks>,
) -> Result<(), RunError> {
    dir.write_checkpoint_with(CHECKPOINT_FILE, |w| {
        write_islands_to(w, cfg, world, islands, timings, marks)
    })
}

/// Writes the checkpoint atomically, streaming it to disk (as [`save_islands`]).
pub fn save(
    dir: &RunDir,
    cfg: &RunConfig,
    world: &World,
    state: &RunState,
) -> Result<(), RunError> {
    dir.write_checkpoint_with(CHECKPOINT_FILE, |w| write_to(w, cfg, world, state))
}

fn refuse(path: &str, why: impl std::fmt::Display) -> RunError {
    RunError::Checkpoint(format!("refusing checkpoint {path}: {why}"))
}

/// Reads and checks a checkpoint from `r` for `cfg` in `world`: every island's state
/// (the run's timing rows in island 0's).
fn read_checked<R: Read + Seek>(
    r: &mut R,
    cfg: &RunConfig,
    world: &World,
    all_islands: bool,
) -> Result<(Vec<RunState>, Option<Marks>), Failure> {
    let len = r.seek(SeekFrom::End(0))?;
    r.seek(SeekFrom::Start(0))?;
    // Header: magic and version.
    let mut first = [0u8; 64];
    let got = read_up_to(r, &mut first)?;
    let first = &first[..got];
    refuse_v1(first)?;
    let version = header_version(first, len)?;
    check_version(version)?;
    let (body_end, count) = check_trailer(r, len)?;
    // Body: the records.
    check_count(count, version, cfg)?;
    let mut z = open_body(r, body_end)?;
    let states = read_body(&mut z, version, count, cfg, world, all_islands)?;
    let mut rest = z.finish();
    if !rest.fill_buf()?.is_empty() {
        return Err("it has bytes between its body and its trailer".into());
    }
    check_islands_agree(&states.0)?;
    Ok(states)
}

fn finish<T>(result: Result<T, Failure>, path: &str) -> Result<T, RunError> {
    result.map_err(|f| match f {
        Failure::Io(e) => RunError::Checkpoint(format!("cannot read checkpoint {path}: {e}")),
        Failure::Refused(why) => refuse(path, why),
    })
}

/// Reads a checkpoint from `r` for `cfg` in `world`, checking everything before using
/// anything; `path` names it in errors.
pub fn read_from<R: Read + Seek>(
    r: &mut R,
    path: &str,
    cfg: &RunConfig,
    world: &World,
) -> Result<RunState, RunError> {
    let mut states = read_islands_from(r, path, cfg, world)?;
    if states.len() != 1 {
        return Err(refuse(
            path,
            format!("it holds {} islands, not one population", states.len()),
        ));
    }
    Ok(states.pop().expect("one"))
}

/// Reads an island run's checkpoint from `r` for `cfg` in `world`: every island's state,
/// the run's timing rows in island 0's.
pub fn read_islands_from<R: Read + Seek>(
    r: &mut R,
    path: &str,
    cfg: &RunConfig,
    world: &World,
) -> Result<Vec<RunState>, RunError> {
    finish(read_checked(r, cfg, world, true), path).map(|(states, _)| states)
}

/// Reads checkpoint bytes holding some of an island run's islands (one MPI rank's, as
/// gathered), checking everything before using anything.
pub fn decode_islands(
    bytes: &[u8],
    path: &str,
    cfg: &RunConfig,
    world: &World,
) -> Result<Vec<RunState>, RunError> {
    finish(
        read_checked(&mut io::Cursor::new(bytes), cfg, world, false),
        path,
    )
    .map(|(states, _)| states)
}

/// Reads checkpoint bytes for `cfg` in `world`, checking everything before using anything.
pub fn decode(
    bytes: &[u8],
    path: &str,
    cfg: &RunConfig,
    world: &World,
) -> Result<RunState, RunError> {
    read_from(&mut io::Cursor::new(bytes), path, cfg, world)
}

/// Loads the checkpoint of a run directory. A directory holding only a format version 1
/// `checkpoint.json` is refused with a line naming that version.
pub fn load(dir: &RunDir, cfg: &RunConfig, world: &World) -> Result<RunState, RunError> {
    let mut states = load_islands(dir, cfg, world)?;
    if states.len() != 1 {
        return Err(RunError::Checkpoint(format!(
            "refusing checkpoint {}: it holds {} islands, not one population",
            dir.file(CHECKPOINT_FILE).display(),
            states.len()
        )));
    }
    Ok(states.pop().expect("one"))
}

/// Loads the checkpoint of an island run's directory: every island's state, the run's
/// timing rows in island 0's.
pub fn load_islands(
    dir: &RunDir,
    cfg: &RunConfig,
    world: &World,
) -> Result<Vec<RunState>, RunError> {
    load_marked(dir, cfg, world).map(|(states, _)| states)
}

/// Loads the checkpoint of a run directory: every island's state (the run's timing rows
/// in island 0's), and where it says the directory's appended files stood (none in a
/// checkpoint of format 6 or before, which holds every row instead).
pub fn load_marked(
    dir: &RunDir,
    cfg: &RunConfig,
    world: &World,
) -> Result<(Vec<RunState>, Option<Marks>), RunError> {
    let p = dir.file(CHECKPOINT_FILE);
    let path = p.display().to_string();
    let file = match dir.open_read(CHECKPOINT_FILE) {
        Ok(f) => f,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            if let Some((old, why)) = v1_in(dir) {
                return Err(refuse(&old.display().to_string(), why));
            }
            return Err(RunError::Checkpoint(format!(
                "cannot read checkpoint {path}: {e}"
            )));
        }
        Err(e) => {
            return Err(RunError::Checkpoint(format!(
                "cannot read checkpoint {path}: {e}"
            )))
        }
    };
    finish(
        read_checked(
            &mut BufReader::with_capacity(1 << 20, file),
            cfg,
            world,
            true,
        ),
        &path,
    )
}
