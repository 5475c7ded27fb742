//! The checkpoint's tests: round trips, the member codec, and every refusal (flipped
//! bytes, truncations, crafted records, other versions, configs and landscapes). In one
//! file apart because they share a small run to checkpoint and cross every concern.

use std::borrow::Cow;
use std::io::Write;
use std::sync::atomic::AtomicBool;

use super::body::{identity, Head, WholeHead};
use super::frame::RecordWriter;
use super::legacy::{OldRow, UntestedRow};
use super::member::ResultRecord;
use super::*;
use crate::eval::CpuEvaluator;
use crate::genome::Symbol;
use crate::run::timings::{TimingRows, Timings};
use crate::run::{execute, AlgorithmKind, RunConfig, RunError, RunState};
use crate::world::World;

fn small(algorithm: AlgorithmKind, genes: usize, head: usize) -> (RunConfig, World) {
    let cfg = RunConfig {
        algorithm,
        population: 8,
        genes,
        head,
        generations: 4,
        seed: 3,
        ..RunConfig::default()
    };
    let world = World::build(
        &cfg.scenario,
        cfg.default_constraints(),
        cfg.weights().unwrap(),
    )
    .unwrap();
    (cfg, world)
}

fn run(cfg: &RunConfig, world: &World) -> RunState {
    let mut eval = CpuEvaluator::with_threads(1).unwrap();
    let mut nothing = |_: &RunState| -> Result<(), RunError> { Ok(()) };
    let mut s = execute(
        cfg,
        world,
        &mut eval,
        None,
        &AtomicBool::new(false),
        &mut nothing,
    )
    .unwrap();
    let mut rows = s.timings.rows().held().to_vec();
    rows[0].timings = Timings {
        evaluation_s: 1.25,
        host_s: 0.5,
        output_s: 0.125,
    };
    s.timings = TimingRows::from(rows);
    s
}

fn refusal(bytes: &[u8], cfg: &RunConfig, world: &World) -> String {
    match decode(bytes, "ck", cfg, world) {
        Ok(_) => panic!("accepted"),
        Err(e) => {
            let m = e.to_string();
            assert!(!m.contains('\n'), "{m}");
            assert!(m.starts_with("refusing checkpoint ck: "), "{m}");
            m
        }
    }
}

#[test]
fn round_trips_exactly_with_timings() {
    for (alg, genes, head) in [
        (AlgorithmKind::Gep, 3, 5),
        (AlgorithmKind::Clonal, 2, 4),
        (AlgorithmKind::Clonalg, 2, 4),
        // A gene of 9 alleles: an odd count leaves a spare nibble.
        (AlgorithmKind::Gep, 1, 2),
    ] {
        let (cfg, world) = small(alg, genes, head);
        let state = run(&cfg, &world);
        let bytes = encode(&cfg, &world, &state);
        assert_eq!(&bytes[..8], b"IODCKPT\0");
        assert_eq!(&bytes[8..12], &VERSION.to_le_bytes());
        let count = u64::from_le_bytes(bytes[bytes.len() - 8..].try_into().unwrap());
        assert_eq!(count, state.population.len() as u64 + 4);
        let back = decode(&bytes, "ck", &cfg, &world).unwrap();
        assert_eq!(back, state);
        assert_eq!(back.timings.rows().held()[0].timings.evaluation_s, 1.25);
        // Writing what was read gives the same bytes.
        assert_eq!(encode(&cfg, &world, &back), bytes);
    }
}

#[test]
fn member_records_pack_two_symbols_per_byte() {
    let (cfg, world) = small(AlgorithmKind::Gep, 3, 5);
    let state = run(&cfg, &world);
    let m = &state.population.member(0);
    let mut rec = MemberRecord::default();
    member_record(m, &mut rec);
    let n = cfg.shape().len();
    assert_eq!(rec.symbols.len(), n.div_ceil(2));
    let xs = m
        .chromosome
        .alleles()
        .iter()
        .filter(|a| a.symbol == Symbol::X)
        .count();
    assert_eq!(rec.constants.len(), xs);
    assert_eq!(
        u32::from(rec.symbols[0] & 0x0f),
        m.chromosome.alleles()[0].symbol.opcode()
    );
    assert_eq!(
        u32::from(rec.symbols[0] >> 4),
        m.chromosome.alleles()[1].symbol.opcode()
    );
    assert_eq!(&record_member(&rec, cfg.shape(), &world).unwrap(), m);
}

#[test]
fn bad_member_records_are_refused() {
    let (cfg, world) = small(AlgorithmKind::Gep, 1, 2);
    let shape = cfg.shape();
    let state = run(&cfg, &world);
    let mut good = MemberRecord::default();
    member_record(&state.population.member(0), &mut good);
    let check = |rec: &MemberRecord, needle: &str| {
        let e = record_member(rec, shape, &world).unwrap_err();
        assert!(e.contains(needle), "{needle:?} not in {e}");
    };
    let mut r = good.clone();
    r.symbols.pop();
    check(&r, "chromosome length");
    let mut r = good.clone();
    *r.symbols.last_mut().unwrap() |= 0x30;
    check(&r, "spare nibble");
    let mut r = good.clone();
    r.symbols[0] = (r.symbols[0] & 0xf0) | 15;
    check(&r, "unknown symbol opcode 15");
    let mut r = good.clone();
    r.constants.push(1);
    check(&r, "more constants");
    // A function (I, opcode 13) in the tail (allele 8 is the last of the gene).
    let mut r = good.clone();
    let last = r.symbols.len() - 1;
    r.symbols[last] = 13;
    // (The constants follow the x's left, whatever the last allele was.)
    let xs = (0..shape.len())
        .filter(|&i| r.symbols[i / 2] >> (4 * (i % 2)) & 0xf == 12)
        .count();
    r.constants.resize(xs, 0);
    check(&r, "invalid");
    // Every symbol a constant, one of them out of range.
    let mut r = good.clone();
    r.symbols = vec![0xcc; r.symbols.len()];
    *r.symbols.last_mut().unwrap() = 0x0c;
    r.constants = vec![0; shape.len()];
    assert!(record_member(&r, shape, &world).is_ok());
    r.constants[3] = crate::layout::MAX_CONST_MILLI + 1;
    check(&r, "invalid");
    r.constants.pop();
    check(&r, "fewer constants");
}

#[test]
fn every_flipped_byte_and_every_truncation_is_refused() {
    let (cfg, world) = small(AlgorithmKind::Clonal, 2, 3);
    let state = run(&cfg, &world);
    let bytes = encode(&cfg, &world, &state);
    for i in 0..bytes.len() {
        for mask in [0x01u8, 0x80, 0xff] {
            let mut b = bytes.clone();
            b[i] ^= mask;
            refusal(&b, &cfg, &world);
            // Behind a repaired checksum the decoder meets the damage itself: it
            // refuses it or (a flipped history float, say) reads some other state,
            // never panics.
            reseal(&mut b);
            if let Err(e) = decode(&b, "ck", &cfg, &world) {
                assert!(!e.to_string().contains('\n'), "{e}");
            }
        }
    }
    for len in 0..bytes.len() {
        let m = refusal(&bytes[..len], &cfg, &world);
        if len < HEADER_LEN {
            assert!(m.contains("truncated"), "{len}: {m}");
        }
        let mut b = bytes[..len].to_vec();
        reseal(&mut b);
        refusal(&b, &cfg, &world);
    }
    let mut longer = bytes.clone();
    longer.push(0);
    refusal(&longer, &cfg, &world);
}

/// Format 3 checkpoint bytes with a hand-made head record and `members` member records.
fn crafted(
    head: &WholeHead<'_, OldRow>,
    member: &MemberRecord,
    members: u64,
    frame_len: Option<u32>,
) -> Vec<u8> {
    by_hand(SINGLE_VERSION, 1, false, |z, w| {
        match frame_len {
            Some(len) => {
                z.write_all(&len.to_le_bytes()).unwrap();
                w.count += 1;
            }
            None => w.put(z, head).unwrap(),
        }
        for _ in 0..members {
            w.put(z, &ResultRecord::of(member)).unwrap();
        }
    })
}

/// Checkpoint bytes of format `version` written by hand: the magic and the version, one
/// zstd frame (at `level`, with its checksum if `checksum`) of the records `body` writes,
/// then the trailer (eight zero bytes and the record count), sealed.
fn by_hand(
    version: u32,
    level: i32,
    checksum: bool,
    body: impl FnOnce(&mut zstd::Encoder<'static, &mut Vec<u8>>, &mut RecordWriter),
) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    let mut z = zstd::Encoder::new(&mut out, level).unwrap();
    z.include_checksum(checksum).unwrap();
    let mut w = RecordWriter {
        buf: Vec::new(),
        count: 0,
    };
    body(&mut z, &mut w);
    z.finish().unwrap();
    out.extend_from_slice(&[0; 8]);
    out.extend_from_slice(&w.count.to_le_bytes());
    reseal(&mut out);
    out
}

#[test]
fn lengths_are_checked_against_the_config() {
    let (cfg, world) = small(AlgorithmKind::Gep, 3, 5);
    let state = run(&cfg, &world);
    let mut rec = MemberRecord::default();
    member_record(&state.best_ever, &mut rec);
    let head = |population: u64| WholeHead {
        config: Cow::Owned(identity(&cfg)),
        generation: state.generation,
        next_id: state.population.next_id,
        population,
        history: Cow::Owned(state.history.held().iter().map(OldRow::of).collect()),
        evaluations: 0,
        node_evaluations: 0,
        landscape: landscape_fingerprint(&world),
        timings: Cow::Owned(Vec::new()),
    };
    // The crafted form of a real state is accepted.
    let n = state.population.len() as u64;
    assert!(decode(&crafted(&head(n), &rec, n + 1, None), "ck", &cfg, &world).is_ok());
    // A population beyond twice pSize, with as many records, is refused before any
    // member is read.
    let big = 2 * cfg.population as u64 + 1;
    let m = refusal(&crafted(&head(big), &rec, big + 1, None), &cfg, &world);
    assert!(m.contains("records; the config allows"), "{m}");
    // A population that disagrees with the history.
    let m = refusal(&crafted(&head(n - 1), &rec, n, None), &cfg, &world);
    assert!(m.contains("population length"), "{m}");
    // A head record declaring 4 GiB.
    let m = refusal(
        &crafted(&head(n), &rec, n + 1, Some(u32::MAX)),
        &cfg,
        &world,
    );
    assert!(m.contains("declares 4294967295 bytes"), "{m}");
    // A member record too long for the shape.
    let mut long = rec.clone();
    long.constants = vec![0; 10_000];
    let m = refusal(&crafted(&head(n), &long, n + 1, None), &cfg, &world);
    assert!(m.contains("member record declares"), "{m}");
    // One record fewer than the head says.
    let m = refusal(&crafted(&head(n), &rec, n, None), &cfg, &world);
    assert!(
        m.contains("records") || m.contains("population length"),
        "{m}"
    );
}

#[test]
fn other_versions_configs_and_landscapes_are_refused() {
    let (cfg, world) = small(AlgorithmKind::Gep, 3, 5);
    let state = run(&cfg, &world);
    let bytes = encode(&cfg, &world, &state);
    let mut v9 = bytes.clone();
    v9[8] = 9;
    let m = refusal(&v9, &cfg, &world);
    assert!(
        m.contains("format version 9, this build reads versions 3 to 8"),
        "{m}"
    );
    let m = refusal(b"not a checkpoint at all", &cfg, &world);
    assert!(m.contains("not an immunooptidrone checkpoint"), "{m}");
    let m = refusal(
        b"immunooptidrone-checkpoint 1 0123456789abcdef\n{\"config\": \"\"}\n",
        &cfg,
        &world,
    );
    assert!(
        m.contains("format version 1, the JSON checkpoints of immunooptidrone 0.1.0")
            && m.contains("cannot be resumed by this build"),
        "{m}"
    );
    let other = RunConfig {
        seed: 4,
        ..cfg.clone()
    };
    let m = refusal(&bytes, &other, &world);
    assert!(m.contains("different config"), "{m}");
    // More generations asked for is fine (`--resume --generations M`), fewer is not.
    let more = RunConfig {
        generations: 9,
        ..cfg.clone()
    };
    assert!(decode(&bytes, "ck", &more, &world).is_ok());
    let fewer = RunConfig {
        generations: 2,
        ..cfg.clone()
    };
    assert!(refusal(&bytes, &fewer, &world).contains("beyond the 2 generations"));
    let mut edited = World::build(
        &cfg.scenario,
        cfg.default_constraints(),
        cfg.weights().unwrap(),
    )
    .unwrap();
    assert_eq!(
        landscape_fingerprint(&edited),
        landscape_fingerprint(&world)
    );
    std::sync::Arc::make_mut(&mut edited.heights)[17] += 1;
    assert_ne!(
        landscape_fingerprint(&edited),
        landscape_fingerprint(&world)
    );
    let m = refusal(&bytes, &cfg, &edited);
    assert!(m.contains("the landscape sar has changed"), "{m}");
}

/// `state` as a checkpoint of format 7 (history rows without the test columns), 6 (every
/// row in the head), 5 (no improvements record either), 4 (history rows without the
/// diversity columns) or 3 (no islands record either), written by hand as those formats
/// were.
fn old_format(version: u32, cfg: &RunConfig, world: &World, state: &RunState) -> Vec<u8> {
    by_hand(version, 3, true, |z, w| {
        if version >= 4 {
            w.put(z, &1u64).unwrap();
        }
        let untested =
            || -> Vec<UntestedRow> { state.history.held().iter().map(UntestedRow::of).collect() };
        fn head<'a, R: Clone>(
            cfg: &RunConfig,
            world: &World,
            state: &'a RunState,
            history: Cow<'a, [R]>,
        ) -> WholeHead<'a, R> {
            WholeHead {
                config: Cow::Owned(identity(cfg)),
                generation: state.generation,
                next_id: state.population.next_id,
                population: state.population.len() as u64,
                history,
                evaluations: state.evaluations,
                node_evaluations: state.node_evaluations,
                landscape: landscape_fingerprint(world),
                timings: Cow::Borrowed(state.timings.rows().held()),
            }
        }
        if version == 7 {
            let h = head(cfg, world, state, Cow::Owned(untested()));
            let timings = &state.timings;
            w.put(
                z,
                &Head {
                    config: h.config,
                    generation: h.generation,
                    next_id: h.next_id,
                    population: h.population,
                    history: h.history,
                    history_rows: state.history.len() as u64,
                    evaluations: h.evaluations,
                    node_evaluations: h.node_evaluations,
                    landscape: h.landscape,
                    timings: h.timings,
                    timing_rows: timings.len() as u64,
                    timing_total: timings.total(),
                    marks: None,
                },
            )
            .unwrap();
        } else if version >= 5 {
            w.put(z, &head(cfg, world, state, Cow::Owned(untested())))
                .unwrap();
        } else {
            let rows: Vec<OldRow> = state.history.held().iter().map(OldRow::of).collect();
            w.put(z, &head(cfg, world, state, Cow::Owned(rows)))
                .unwrap();
        }
        let mut rec = MemberRecord::default();
        for i in 0..state.population.len() {
            stored_record(&state.population, i, &mut rec, false);
            w.put(z, &ResultRecord::of(&rec)).unwrap();
        }
        member_record(&state.best_ever, &mut rec);
        w.put(z, &ResultRecord::of(&rec)).unwrap();
        if version >= 6 {
            w.put(z, &state.improvements).unwrap();
        }
    })
}

#[test]
fn formats_7_to_3_read_with_improvements_from_the_history_and_resume_exactly() {
    let (cfg, world) = small(AlgorithmKind::Clonalg, 2, 4);
    let state = run(&cfg, &world);
    assert!(state
        .history
        .held()
        .iter()
        .all(|r| r.distinct_flights.is_some() && r.mean_hamming.is_some()));
    // What an old checkpoint gives: the improvements generation by generation, and
    // before format 5 the diversity columns emptied.
    let mut coarse = state.clone();
    coarse.improvements = RunState::improvements_of(state.history.held());
    assert_ne!(coarse.improvements, state.improvements);
    let mut emptied = coarse.clone();
    let rows: Vec<_> = emptied
        .history
        .held()
        .iter()
        .map(|r| crate::run::HistoryRow {
            distinct_flights: None,
            mean_hamming: None,
            ..*r
        })
        .collect();
    emptied.history = rows.into();
    let longer = RunConfig {
        generations: 7,
        ..cfg.clone()
    };
    let whole = run(&longer, &world);
    for version in [7, 6, 5, 4, 3] {
        let bytes = old_format(version, &cfg, &world, &state);
        let back = decode(&bytes, "ck", &cfg, &world).unwrap();
        let want = match version {
            6 | 7 => &state,
            5 => &coarse,
            _ => &emptied,
        };
        assert_eq!(&back, want, "format {version}");
        // Never earlier than the drones flew: at every budget the coarse best is no
        // better than the exact one.
        for n in 0..=state.evaluations {
            assert!(
                back.best_at(n).unwrap_or(f64::INFINITY)
                    >= state.best_at(n).unwrap_or(f64::INFINITY)
            );
        }
        // Written again, it is today's format and keeps what it had.
        let again = encode(&cfg, &world, &back);
        assert_eq!(&again[8..12], &VERSION.to_le_bytes());
        assert_eq!(&decode(&again, "ck", &cfg, &world).unwrap(), want);
        let text = crate::persist::files::history_csv(back.history.held());
        assert_eq!(
            text.lines().nth(1).unwrap().ends_with(",,"),
            version < 5,
            "{text}"
        );
        // Resumed, the new generations' rows are the uninterrupted run's, diversity
        // included; the old ones keep their empty columns.
        let mut eval = CpuEvaluator::with_threads(2).unwrap();
        let mut nothing = |_: &RunState| -> Result<(), RunError> { Ok(()) };
        let resumed = execute(
            &longer,
            &world,
            &mut eval,
            Some(back),
            &AtomicBool::new(false),
            &mut nothing,
        )
        .unwrap();
        let g = state.history.len();
        let (rows, whole_rows) = (resumed.history.held(), whole.history.held());
        assert_eq!(rows[..g], *want.history.held(), "format {version}");
        assert_eq!(rows[g..], whole_rows[g..], "format {version}");
        assert_eq!(resumed.population, whole.population);
    }
}

#[test]
fn format_7_holds_the_latest_rows_and_the_files_marks() {
    let (cfg, world) = small(AlgorithmKind::Gep, 3, 5);
    let mut state = run(&cfg, &world);
    let every = state.clone();
    state.keep(crate::run::Keep::Latest);
    assert_eq!(state.history.held().len(), 3);
    assert_eq!(state.history.len(), every.history.len());
    // Round trip: the rows held and the counts of every row, the timings' sum kept.
    let back = decode(&encode(&cfg, &world, &state), "ck", &cfg, &world).unwrap();
    assert_eq!(back, state);
    assert_eq!(back.timings.total(), every.timings.total());
    // The marks of a run directory's files go with the checkpoint and come back.
    let t = tempfile::tempdir().unwrap();
    let dir = crate::persist::dir::RunDir::create(&t.path().join("run"), false).unwrap();
    let marks = crate::persist::ledger::Marks {
        history: crate::persist::ledger::FileMark {
            rows: 5,
            bytes: 900,
            digest: 7,
        },
        timings: Default::default(),
    };
    save_islands(&dir, &cfg, &world, &[&state], &state.timings, Some(marks)).unwrap();
    let (states, got) = load_marked(&dir, &cfg, &world).unwrap();
    assert_eq!((states, got), (vec![state.clone()], Some(marks)));
    // Rows that are neither every row nor the first and the latest are refused.
    let mut gap = state.clone();
    let held = gap.history.held().to_vec();
    gap.history = crate::run::Rows::from(vec![held[0], held[2]]);
    let m = refusal(&encode(&cfg, &world, &gap), &cfg, &world);
    assert!(m.contains("history and generation disagree"), "{m}");
}
