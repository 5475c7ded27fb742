//! Islands over MPI (the `mpi` feature, rsmpi over Open MPI): `mpirun -n R
//! immunooptidrone run --mpi --islands N …` gives rank r the islands `r·N/R ..
//! (r+1)·N/R`, each rank evaluating its own on its own backend. Rank 0 resolves the config
//! (and, resuming, reads the checkpoint) and broadcasts both; every rank then steps its
//! islands in lockstep. At a migration every rank all-gathers the emigrants (each island's
//! best M as checkpoint member records) and keeps what its islands receive, in order of
//! the sending island, so the run is the in-process run's ([`crate::run::islands`]). After
//! each generation rank 0 gathers the islands' history rows; every `--checkpoint-every`
//! generations, at a stop and at the end it gathers every island whole (as checkpoint
//! records) and writes the run directory (holding its lock). A stop (SIGINT, SIGTERM) on
//! any rank is agreed by all after the generation in flight, with its signal: every rank
//! ends as the signalled one would, rank 0 reporting [`super::Outcome::Interrupted`] with
//! that signal. An error on a rank ends the whole job with
//! `MPI_Abort`, after one line naming the rank and the cause.

use mpi::collective::SystemOperation;
use mpi::datatype::PartitionMut;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::Count;

use super::{
    drive, new_dir, open_resume, resolved, resume_islands_state, Drive, Events, Held, Output,
    Placement, Quiet, RunRequest, RunResult, Start, StopFlag,
};
use crate::algo::Member;
use crate::eval::gpu::GPU_INDEX_ENV;
use crate::persist::checkpoint::{self, member_record, record_member, MemberRecord};
use crate::persist::dir::RunDir;
use crate::persist::files::CHECKPOINT_FILE;
use crate::persist::ledger::Ledger;
use crate::run::islands::{senders, Exchange, Gathered, IslandsState};
use crate::run::{HistoryRow, Keep, RunConfig, RunError, TimingRows};
use crate::world::World;

/// The islands of rank `rank` of `ranks`, for `n` islands.
pub fn islands_of(rank: usize, ranks: usize, n: usize) -> std::ops::Range<usize> {
    rank * n / ranks..(rank + 1) * n / ranks
}

fn mpi_error(what: impl std::fmt::Display) -> RunError {
    RunError::Other(what.to_string())
}

/// Everyone's bytes, in rank order.
fn all_gather_bytes(world: &SimpleCommunicator, mine: &[u8]) -> Vec<Vec<u8>> {
    let n = world.size() as usize;
    let mut counts = vec![0 as Count; n];
    world.all_gather_into(&(mine.len() as Count), &mut counts[..]);
    let displs = displacements(&counts);
    let mut all = vec![0u8; counts.iter().map(|&c| c as usize).sum()];
    {
        let mut part = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
        world.all_gather_varcount_into(mine, &mut part);
    }
    split(&all, &counts, &displs)
}

/// Everyone's bytes at rank 0, in rank order (`None` elsewhere).
fn gather_bytes(world: &SimpleCommunicator, mine: &[u8]) -> Option<Vec<Vec<u8>>> {
    let root = world.process_at_rank(0);
    let len = mine.len() as Count;
    if world.rank() != 0 {
        root.gather_into(&len);
        root.gather_varcount_into(mine);
        return None;
    }
    let mut counts = vec![0 as Count; world.size() as usize];
    root.gather_into_root(&len, &mut counts[..]);
    let displs = displacements(&counts);
    let mut all = vec![0u8; counts.iter().map(|&c| c as usize).sum()];
    {
        let mut part = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
        root.gather_varcount_into_root(mine, &mut part);
    }
    Some(split(&all, &counts, &displs))
}

/// Rank 0's bytes, everywhere.
fn broadcast_bytes(world: &SimpleCommunicator, mine: Vec<u8>) -> Vec<u8> {
    let root = world.process_at_rank(0);
    let mut len = mine.len() as u64;
    root.broadcast_into(&mut len);
    let mut buf = if world.rank() == 0 {
        mine
    } else {
        vec![0u8; len as usize]
    };
    // (Open MPI refuses an empty buffer's dangling pointer.)
    if len > 0 {
        root.broadcast_into(&mut buf[..]);
    }
    buf
}

fn displacements(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0, |acc, &c| {
            let d = *acc;
            *acc += c;
            Some(d)
        })
        .collect()
}

fn split(all: &[u8], counts: &[Count], displs: &[Count]) -> Vec<Vec<u8>> {
    counts
        .iter()
        .zip(displs)
        .map(|(&c, &d)| all[d as usize..(d + c) as usize].to_vec())
        .collect()
}

/// The islands of one rank of an MPI job.
pub struct MpiExchange<'a> {
    world: &'a SimpleCommunicator,
    cfg: &'a RunConfig,
    land: &'a World,
    local: std::ops::Range<usize>,
    /// This rank's stop flag, raised (with the agreed signal) when any rank stops.
    stop: StopFlag,
}

/// A stop as the ranks agree on it: 0 none, 1 raised by no signal, `s + 1` raised by
/// signal `s`; the largest of the ranks' codes wins.
fn stop_code(stop: &StopFlag) -> i32 {
    match (stop.is_raised(), stop.signal()) {
        (false, _) => 0,
        (true, None) => 1,
        (true, Some(s)) => s.saturating_add(1),
    }
}

/// One island's latest row and counts, as gathered between checkpoints.
#[derive(serde::Serialize, serde::Deserialize)]
struct Latest {
    row: HistoryRow,
    evaluations: u64,
    node_evaluations: u64,
}

impl Exchange for MpiExchange<'_> {
    fn local(&self) -> std::ops::Range<usize> {
        self.local.clone()
    }

    fn migrate(
        &mut self,
        plan: &[Vec<usize>],
        emigrants: Vec<Vec<Member>>,
    ) -> Result<Vec<Vec<Member>>, RunError> {
        let mut rec = MemberRecord::default();
        let mine: Vec<Vec<MemberRecord>> = emigrants
            .iter()
            .map(|ms| {
                ms.iter()
                    .map(|m| {
                        member_record(m, &mut rec);
                        rec.clone()
                    })
                    .collect()
            })
            .collect();
        let bytes = postcard::to_allocvec(&mine).map_err(mpi_error)?;
        let n = self.cfg.islands.count;
        // Every island's emigrants, by island.
        let mut all: Vec<Vec<MemberRecord>> = Vec::with_capacity(n);
        for (r, b) in all_gather_bytes(self.world, &bytes).into_iter().enumerate() {
            let theirs: Vec<Vec<MemberRecord>> = postcard::from_bytes(&b)
                .map_err(|e| mpi_error(format!("rank {r}'s emigrants are malformed: {e}")))?;
            all.extend(theirs);
        }
        if all.len() != n {
            return Err(mpi_error(format!(
                "the ranks sent the emigrants of {} islands, not {n}",
                all.len()
            )));
        }
        let shape = self.cfg.shape();
        let from = senders(plan);
        self.local
            .clone()
            .map(|j| {
                let mut got = Vec::new();
                for &i in &from[j] {
                    for r in &all[i] {
                        got.push(record_member(r, shape, self.land).map_err(|e| {
                            mpi_error(format!("an emigrant of island {i} is invalid: {e}"))
                        })?);
                    }
                }
                Ok(got)
            })
            .collect()
    }

    fn any_stop(&mut self, stop: bool) -> Result<bool, RunError> {
        // The signal travels with the stop, so every rank ends as the signalled one
        // would (its flag raised with the agreed signal; rank 0 reports it).
        let mine = if stop {
            stop_code(&self.stop).max(1)
        } else {
            0
        };
        let mut agreed = 0i32;
        self.world
            .all_reduce_into(&mine, &mut agreed, SystemOperation::max());
        if agreed != 0 {
            self.stop.raise((agreed > 1).then(|| agreed - 1));
        }
        Ok(agreed != 0)
    }

    fn gather(
        &mut self,
        local: &IslandsState,
        full: bool,
        view: &mut Option<IslandsState>,
    ) -> Result<Gathered, RunError> {
        let cfg = self.cfg;
        let mine = if full {
            let islands: Vec<&crate::run::RunState> = local.islands.iter().collect();
            let mut out = Vec::new();
            checkpoint::write_islands_to(
                &mut out,
                cfg,
                self.land,
                &islands,
                &TimingRows::default(),
                None,
            )
            .map_err(mpi_error)?;
            out
        } else {
            let latest: Vec<Latest> = local
                .islands
                .iter()
                .map(|s| Latest {
                    row: *s.history.last().expect("a row per generation"),
                    evaluations: s.evaluations,
                    node_evaluations: s.node_evaluations,
                })
                .collect();
            postcard::to_allocvec(&latest).map_err(mpi_error)?
        };
        let Some(all) = gather_bytes(self.world, &mine) else {
            return Ok(Gathered::Elsewhere);
        };
        if full {
            let mut islands = Vec::with_capacity(cfg.islands.count);
            for (r, b) in all.iter().enumerate() {
                islands.extend(
                    checkpoint::decode_islands(b, &format!("rank {r}'s islands"), cfg, self.land)
                        .map_err(|e| mpi_error(format!("rank {r}: {e}")))?,
                );
            }
            // The run directory's files hold the rows: the view keeps the latest, as
            // the ranks' own states do.
            for island in &mut islands {
                island.keep(Keep::Latest);
            }
            *view = Some(IslandsState {
                generation: local.generation,
                first: 0,
                islands,
                timings: local.timings.clone(),
            });
        } else {
            let v = view
                .as_mut()
                .ok_or_else(|| mpi_error("rank 0 has no full state to bring up to date"))?;
            let mut k = 0;
            for (r, b) in all.iter().enumerate() {
                let latest: Vec<Latest> = postcard::from_bytes(b).map_err(|e| {
                    mpi_error(format!("rank {r}'s history rows are malformed: {e}"))
                })?;
                for l in latest {
                    let island = v
                        .islands
                        .get_mut(k)
                        .ok_or_else(|| mpi_error("more history rows than islands"))?;
                    island.history.push(l.row);
                    island.generation = l.row.generation;
                    island.evaluations = l.evaluations;
                    island.node_evaluations = l.node_evaluations;
                    k += 1;
                }
            }
            v.generation = local.generation;
            if let Some(row) = local.timings.last() {
                v.timings.push(*row);
            }
        }
        Ok(Gathered::View)
    }
}

/// Runs a request's islands over the ranks of the MPI job this process belongs to
/// (initialising MPI), telling `events` on rank 0 alone; on an error on any rank of
/// several, prints one line naming the rank and ends the whole job with `MPI_Abort`.
pub fn run(request: RunRequest<'_>, events: &mut dyn Events) -> Result<RunResult, RunError> {
    let Some(universe) = mpi::initialize() else {
        return Err(RunError::Other("MPI is already initialised".into()));
    };
    let world = universe.world();
    let (rank, size) = (world.rank(), world.size());
    match run_rank(&world, request, events) {
        Ok(r) => Ok(r),
        Err(e) if size > 1 => {
            // Never a panic, whatever stderr is: the job ends next.
            use std::io::Write as _;
            let _ = writeln!(
                std::io::stderr(),
                "error: rank {rank} of {size}: {}",
                one_line(&e)
            );
            world.abort(1)
        }
        Err(e) => Err(RunError::Other(format!("rank 0 of 1: {}", one_line(&e)))),
    }
}

fn one_line(e: &RunError) -> String {
    e.to_string().replace('\n', " ")
}

fn run_rank(
    world: &SimpleCommunicator,
    request: RunRequest<'_>,
    events: &mut dyn Events,
) -> Result<RunResult, RunError> {
    let (rank, ranks) = (world.rank() as usize, world.size() as usize);
    let (start, evaluator, settings) = request.split();
    // Rank 0 resolves the config and the run directory (reading the checkpoint when
    // resuming); then every rank gets the config's TOML and the checkpoint's bytes.
    let mut setup: Result<Setup, RunError> = Err(RunError::Other("not set up".into()));
    if rank == 0 {
        setup = root_setup(&start);
    }
    let mut flag = i32::from(setup.is_ok());
    world.process_at_rank(0).broadcast_into(&mut flag);
    if flag == 0 {
        // Rank 0 says why and ends the job; the others wait for that, quietly (rank 0
        // never enters this barrier).
        return match setup {
            Err(e) if rank == 0 => Err(e),
            _ => {
                world.barrier();
                Err(mpi_error("rank 0 could not set the run up"))
            }
        };
    }
    let (toml, ck, dir, ledger) = match setup {
        Ok((t, c, d, l)) => (t.into_bytes(), c, d, l),
        Err(_) => (Vec::new(), Vec::new(), None, None),
    };
    if let Some(n) = dir.as_ref().and_then(RunDir::note) {
        events.note(n);
    }
    let toml = broadcast_bytes(world, toml);
    let ck = broadcast_bytes(world, ck);
    let toml = String::from_utf8(toml).map_err(|e| mpi_error(format!("the config: {e}")))?;
    let cfg = RunConfig::from_toml(&toml, None)?;
    let land = cfg.world()?;
    let n = cfg.islands.count;
    if ranks > n {
        return Err(mpi_error(format!(
            "{n} island(s) over {ranks} ranks: every rank needs one island at least"
        )));
    }
    let local = islands_of(rank, ranks, n);
    let resume = if ck.is_empty() {
        None
    } else {
        let states = checkpoint::decode_islands(&ck, CHECKPOINT_FILE, &cfg, &land)?;
        if states.len() != n {
            return Err(RunError::Checkpoint(format!(
                "the checkpoint holds {} islands; the config has {n}",
                states.len()
            )));
        }
        Some(resume_islands_state(states, local.clone())?)
    };
    // One rank per GPU: a rank opens the GPU of its local rank (its rank among the ranks
    // sharing its host), unless IMMUNOOPTIDRONE_GPU_INDEX names one.
    let gpu_index = match std::env::var_os(GPU_INDEX_ENV) {
        Some(_) => None,
        None => Some(world.split_shared(world.rank()).rank() as usize),
    };
    let (mut held, note) = Held::open(evaluator, Placement { gpu_index })?;
    let mut exchange = MpiExchange {
        world,
        cfg: &cfg,
        land: &land,
        local,
        stop: settings.stop.clone(),
    };
    let mut quiet = Quiet;
    drive(Drive {
        cfg: &cfg,
        world: &land,
        dir: dir.as_ref(),
        ledger,
        resume,
        evaluator: held.get(),
        note: if rank == 0 { note } else { None },
        exchange: Some(&mut exchange),
        settings,
        events: if rank == 0 { events } else { &mut quiet },
    })
}

/// Rank 0's part of the setup: the resolved config's TOML, the checkpoint's bytes (empty
/// for a new run), the run directory and, resumed, its appended files.
type Setup = (String, Vec<u8>, Option<RunDir>, Option<Ledger>);

/// Rank 0's part of the setup ([`Setup`]).
fn root_setup(start: &Start) -> Result<Setup, RunError> {
    match start {
        Start::Resume {
            dir,
            generations,
            max_evaluations,
        } => {
            // Checked here (the checkpoint read whole); every rank decodes its bytes.
            let r = open_resume(dir, *generations, *max_evaluations)?;
            let file = r.dir.file(checkpoint::CHECKPOINT_FILE);
            let ck = std::fs::read(&file).map_err(|e| {
                RunError::Checkpoint(format!("cannot read checkpoint {}: {e}", file.display()))
            })?;
            Ok((r.config.to_toml(), ck, Some(r.dir), Some(r.ledger)))
        }
        Start::New { config, output } => {
            let (cfg, _) = resolved(config)?;
            let dir = match output {
                Output::Nowhere => None,
                Output::Dir { path, force } => Some(new_dir(&cfg, path.clone(), *force)?),
            };
            Ok((cfg.to_toml(), Vec::new(), dir, None))
        }
    }
}
