//! Checkpoints: everything needed to continue a run exactly, in `checkpoint.zst`.
//!
//! The random streams are keyed by generation, individual and operator, so a run's whole
//! future is fixed by its resolved config, its generation counter, its population (with
//! each member's id and flight result) and its id counter. A checkpoint holds those, the
//! history rows the state holds (generation 0's and the latest where the run directory's
//! `history.csv` holds the rest) with the count of every row, the best member seen, the
//! latest timing rows with their sum, where the run directory's appended files stood
//! ([`crate::persist::ledger::Marks`]) and a fingerprint of the landscape it flew over.
//!
//! ## Format (version 8)
//!
//! ```text
//! header   8 bytes  magic "IODCKPT\0"
//!          4 bytes  format version, u32 little-endian (8)
//! body     one zstd frame (with zstd's own content checksum) of records, each a u32
//!          little-endian length and a postcard value: the islands record (the island
//!          count, 1 for a single-population run), then per island its head record, one
//!          member record per member, its best_ever's record and its improvements record
//! trailer  8 bytes  xxh3-64 of the header and the body, u64 little-endian
//!          8 bytes  the number of records, u64 little-endian
//! ```
//!
//! Version 8's history rows hold the test set's columns (`test_fitness`, `test_success`)
//! and its member records an optional stored evaluation (a drone evaluated over a set of
//! training scenarios, whose fitness its one flight result does not give again); version
//! 7's lack both and are still read (empty columns, evaluations computed from the result).
//! Version 7's head record holds only the rows the state holds, the count of every row,
//! the sum of every timing row and the marks of `history.csv` and `timings.csv` (island
//! 0's); version 6's held every row and no marks, and is still read (a resume rewrites
//! the two files from its rows).
//!
//! The improvements record (new in version 6) is the island's
//! [`RunState::improvements`](crate::run::RunState::improvements): every drone that flew
//! lower than all before it, as (drones flown when it flew, its fitness), so that a
//! resumed run's fixed-budget best ([`RunState::best_at`](crate::run::RunState::best_at))
//! is the uninterrupted run's, inside a generation too. Version 5 is version 6 without it:
//! its improvements are read from the history, generation by generation (each
//! generation's best at the drones flown by its end), never earlier than they flew.
//! Version 4 is version 5 with history rows that lack the diversity columns
//! (`distinct_flights`, `mean_hamming`); version 3, the single-population format before
//! islands, is version 4's body without the islands record. This build still reads both:
//! their rows' diversity columns are empty (`None`, empty cells in `history.csv`). Version 2, whose history rows lack the
//! running count of drones flown, is refused. An island run's timing rows (one per
//! generation for the whole run) are in island 0's head record; the other islands' are
//! empty.
//!
//! The head record holds the config identity (the resolved config without its generation
//! count and evaluation budget, as TOML), the generation, the id counter, the population
//! length, the history rows (with each row's running count of drone evaluations, new in
//! version 3, and its diversity columns, new in version 5), the drone and node evaluation counts, the landscape fingerprint
//! ([`landscape_fingerprint`]) and the per-generation timing rows ([`TimingRow`](crate::run::timings::TimingRow)). A
//! member record holds the id, the alleles' symbol opcodes packed two per byte (low nibble
//! first, the population store's own packing), the constants of the `x` alleles in order
//! (zigzag varints), the flight result and, where stored, the evaluation ([`StoredEval`]);
//! see [`stored_record`], [`member_record`] and
//! [`record_alleles`].
//!
//! Writing streams the records through a buffered zstd encoder into a temporary file that
//! is fsynced and renamed over the checkpoint; nothing is built whole in memory. Reading
//! streams too: a first pass checks the magic, the version and the checksum; a second pass
//! decodes the records, checking every length against the config's limits before
//! allocating. A checkpoint that is corrupt, truncated, of another format version (such as
//! the JSON `checkpoint.json` of format version 1) or written for another config or
//! another landscape is refused whole with one line, never half-loaded.
//!
//! One concern a file, each importing only those above it in this list:
//! - `member`: the member codec ([`MemberRecord`]), shared with MPI migration;
//! - `frame`: the file name, header, zstd body of records, trailer and checksum;
//! - `legacy`: earlier formats (version 1's JSON refused, 2 refused, 3 to 7 read);
//! - `body`: a run's state as records (the islands, head and member records);
//! - `io`: whole checkpoints to and from streams, bytes and run directories.

mod body;
mod frame;
mod io;
mod legacy;
mod member;
#[cfg(test)]
mod tests;

pub use body::landscape_fingerprint;
pub use frame::{reseal, CHECKPOINT_FILE, HEADER_LEN, MAGIC, TRAILER_LEN, VERSION};
pub use io::{
    decode, decode_islands, encode, load, load_islands, load_marked, read_from, read_islands_from,
    save, save_islands, write_islands_to, write_to,
};
pub use legacy::{OLD_CHECKPOINT_FILE, SINGLE_VERSION};
pub use member::{
    member_record, record_alleles, record_member, stored_record, MemberRecord, StoredEval,
};
