#!/usr/bin/env python3
"""Writes the EPSG tables the GeoTIFF loader looks CRS codes up in, from PROJ's copy of
the EPSG registry (proj.db; Debian: apt-get install proj-data):

- data/epsg/units.tsv: every EPSG unit of length or angle, with its factor to metres or
  to degrees;
- data/epsg/crs.tsv: every EPSG projected, geographic and vertical CRS whose code fits a
  GeoTIFF key (below 65536), with the unit of its horizontal (or vertical) axes and, for
  a vertical CRS, the direction its axis points (up: heights, down: depths).

Run from anywhere: python3 scripts/epsg-table.py [--proj-db PATH] [--check]. With
--check it writes nothing and exits 1, naming the first difference, if the committed
tables differ from what proj.db gives (tests/epsg_table.rs runs it).
"""
import argparse
import math
import os
import sqlite3
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "data", "epsg")
DEGREE = math.pi / 180.0


def units(db):
    rows = ["# code\ttype\tfactor\tname\tshort (EPSG units from proj.db; length: metres per unit, angle: degrees per unit)"]
    for code, name, kind, factor, short in db.execute(
        "select cast(code as integer), name, type, conv_factor, proj_short_name from unit_of_measure "
        "where auth_name = 'EPSG' and type in ('length', 'angle') order by cast(code as integer)"
    ):
        if " per " in name:
            continue  # rates (arc-seconds per year, ...), not units a CRS axis has
        if factor is None:
            # The sexagesimal representations (degree minute second, DMS, ...) have no
            # factor; libgeotiff reads their values as degrees, and so does the loader.
            if kind != "angle":
                continue
            value = 1.0
        else:
            # EPSG gives angles in radians to 16 digits (a degree is 0.0174532925199433);
            # degrees per unit to 12 digits make a degree 1 and a grad 0.9 exactly.
            value = factor if kind == "length" else float(f"{factor / DEGREE:.12g}")
        rows.append(f"{code}\t{kind}\t{value!r}\t{name}\t{short or ''}")
    return rows


def crss(db):
    rows = ["# code\tkind\tunit\taxis\tname (EPSG CRSs from proj.db; unit: an EPSG unit code of its horizontal or vertical axes; axis: up or down for a vertical CRS)"]
    queries = [
        ("projected", "projected_crs", ""),
        ("geographic", "geodetic_crs", "and c.type like 'geographic%'"),
        ("vertical", "vertical_crs", ""),
    ]
    out = []
    for kind, table, extra in queries:
        for code, name, cs_auth, cs_code in db.execute(
            f"select cast(code as integer), name, coordinate_system_auth_name, coordinate_system_code "
            f"from {table} c where auth_name = 'EPSG' and cast(code as integer) < 65536 {extra}"
        ):
            axes = db.execute(
                "select orientation, cast(uom_code as integer) from axis "
                "where coordinate_system_auth_name = ? and coordinate_system_code = ? "
                "order by coordinate_system_order",
                (cs_auth, cs_code),
            ).fetchall()
            if kind == "vertical":
                unit, direction = axes[0][1], axes[0][0]
            else:
                # The horizontal axes (a geographic 3D CRS's third axis, up, is a height).
                horizontal = sorted({u for o, u in axes if o not in ("up", "down")})
                if len(horizontal) != 1:
                    sys.exit(f"EPSG:{code} has horizontal axes in units {horizontal}")
                unit, direction = horizontal[0], "-"
            out.append((code, kind, unit, direction, name))
    for code, kind, unit, direction, name in sorted(out):
        rows.append(f"{code}\t{kind}\t{unit}\t{direction}\t{name}")
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--proj-db", default="/usr/share/proj/proj.db")
    p.add_argument("--check", action="store_true")
    a = p.parse_args()
    if not os.path.exists(a.proj_db):
        sys.exit(f"{a.proj_db} not found (Debian: apt-get install proj-data)")
    db = sqlite3.connect(f"file:{a.proj_db}?mode=ro", uri=True)
    (version,) = db.execute("select value from metadata where key = 'EPSG.VERSION'").fetchone()
    tables = {"units.tsv": units(db), "crs.tsv": crss(db)}
    for name, rows in tables.items():
        text = f"# EPSG registry {version}, from proj.db by scripts/epsg-table.py; do not edit\n" + "\n".join(rows) + "\n"
        path = os.path.join(OUT, name)
        if a.check:
            old = open(path, encoding="utf-8").read() if os.path.exists(path) else ""
            if old != text:
                new_lines, old_lines = text.splitlines(), old.splitlines()
                for i, (n, o) in enumerate(zip(new_lines, old_lines + [""] * len(new_lines))):
                    if n != o:
                        sys.exit(f"data/epsg/{name} differs from {a.proj_db} at line {i + 1}: committed {o!r}, proj.db gives {n!r}; run scripts/epsg-table.py")
                sys.exit(f"data/epsg/{name} has lines beyond what {a.proj_db} gives; run scripts/epsg-table.py")
        else:
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
    if not a.check:
        print(f"wrote data/epsg/units.tsv ({len(tables['units.tsv']) - 1} units) and data/epsg/crs.tsv ({len(tables['crs.tsv']) - 1} CRSs), EPSG {version}")


if __name__ == "__main__":
    main()
