//! The EPSG tables the GeoTIFF loader looks CRS codes up in (`data/epsg/`) are what
//! PROJ's copy of the registry (`/usr/share/proj/proj.db`, Debian's proj-data) gives:
//! `scripts/epsg-table.py --check` regenerates them in memory and names the first line
//! that differs. Without proj.db the check is skipped, except under CI, which installs it.

use std::path::Path;
use std::process::Command;

const PROJ_DB: &str = "/usr/share/proj/proj.db";

#[test]
fn the_epsg_tables_are_what_proj_db_gives() {
    if !Path::new(PROJ_DB).exists() {
        assert!(
            std::env::var_os("CI").is_none(),
            "{PROJ_DB} is missing: .ci/run installs proj-data"
        );
        eprintln!("skipped: {PROJ_DB} is missing (apt-get install proj-data)");
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/epsg-table.py");
    let out = Command::new("python3")
        .arg(&script)
        .args(["--check", "--proj-db", PROJ_DB])
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
