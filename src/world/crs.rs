//! A GeoTIFF's CRS as the loader applies it: whether it is projected or geographic, the
//! unit of its horizontal axes and where that unit comes from, and its vertical part
//! (unit, and whether its axis points down: a depth). Resolved as libgeotiff resolves
//! GeoKeys (a units key over the unit of the CRS code, the code's unit looked up in the
//! EPSG registry: [`super::epsg`]), or from WKT (a PAM sidecar's `<SRS>`, a `.prj`).

use super::epsg::{self, Kind};
use super::geotiff_meta::{GeoKeys, Vertical};
use super::wkt;

/// A unit as applied: its name, metres (or, for a geographic CRS, degrees) per unit, and
/// where it comes from.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Unit {
    /// "US survey foot", "degree", "grad", …
    pub name: String,
    /// Metres per unit (projected), degrees per unit (geographic).
    pub factor: f64,
    /// Where it comes from: "ProjLinearUnits key (EPSG unit 9003)", "ProjectedCSType
    /// EPSG:2227 (NAD83 / …)", "the PAM sidecar's SRS", "no key, code or side file: …".
    pub from: String,
}

/// The CRS a GeoTIFF is read in.
#[derive(Clone, Debug, PartialEq)]
pub struct Crs {
    /// `EPSG:2227`, or a citation or WKT name; none if the file names none.
    pub label: Option<String>,
    /// Whether it is geographic (angles, converted to metres at the map's latitude).
    pub geographic: bool,
    /// The unit of its horizontal axes.
    pub horizontal: Unit,
    /// Its vertical part, if it has one.
    pub vertical: Option<Vertical>,
}

/// Metres per degree of latitude and of longitude at latitude `lat` (degrees), on the
/// WGS 84 ellipsoid (the usual series expansion).
pub fn metres_per_degree(lat: f64) -> (f64, f64) {
    let p = lat.to_radians();
    let per_lat = 111_132.954 - 559.822 * (2.0 * p).cos() + 1.175 * (4.0 * p).cos();
    let per_lon = 111_412.84 * p.cos() - 93.5 * (3.0 * p).cos() + 0.118 * (5.0 * p).cos();
    (per_lat, per_lon)
}

/// A code that names a CRS (0 and 32767, user-defined, do not).
fn named(code: Option<u16>) -> Option<u16> {
    code.filter(|c| *c != 0 && *c != 32767)
}

fn registry_crs(code: u16, kind: Kind, key: &str) -> Result<&'static epsg::Crs, String> {
    let c = epsg::crs(code).ok_or_else(|| {
        format!(
            "its {key} EPSG:{code} is not in the EPSG registry (EPSG {}, from PROJ's proj.db), so its unit is unknown; assign a CRS with gdal_edit.py -a_srs EPSG:…",
            epsg::version()
        )
    })?;
    if c.kind != kind {
        return Err(format!(
            "its {key} {} is a {} CRS, not a {} one",
            c.label(),
            c.kind.name(),
            kind.name()
        ));
    }
    Ok(c)
}

fn registry_unit(code: u16, angle: bool, what: &str) -> Result<&'static epsg::Unit, String> {
    epsg::unit(code)
        .filter(|u| u.angle == angle)
        .ok_or_else(|| {
            format!(
                "{what} is EPSG unit {code}, which is not an EPSG unit of {}",
                if angle { "angle" } else { "length" }
            )
        })
}

/// The CRS the GeoKeys describe. A unit key wins over the unit of the CRS code (as in
/// libgeotiff); with neither, metres (or degrees) are assumed, as GDAL assumes them.
pub fn from_keys(k: &GeoKeys) -> Result<Crs, String> {
    let geographic = match k.model_type {
        Some(2) => true,
        Some(1) | Some(3) => false,
        // No model type: geographic only if it names a geographic CRS and no projected one.
        _ => k.geographic_type.is_some() && k.projected_type.is_none(),
    };
    let (units_key, code_key, kind, code, key_unit) = if geographic {
        let key = k.angular_units;
        (
            "GeogAngularUnits",
            "GeographicType",
            Kind::Geographic,
            k.geographic_type,
            key,
        )
    } else {
        let key = k.linear_units;
        (
            "ProjLinearUnits",
            "ProjectedCSType",
            Kind::Projected,
            k.projected_type,
            key,
        )
    };
    let code = named(code);
    let entry = code.map(|c| registry_crs(c, kind, code_key)).transpose()?;
    let horizontal = if let Some(u) = key_unit {
        let x = registry_unit(u, geographic, &format!("its {units_key} key"))?;
        Unit {
            name: x.name.into(),
            factor: x.factor,
            from: format!("{units_key} key (EPSG unit {u})"),
        }
    } else if let Some(e) = entry {
        let x = registry_unit(e.unit, geographic, &format!("the unit of {}", e.label()))?;
        Unit {
            name: x.name.into(),
            factor: x.factor,
            from: format!("{code_key} {}", e.label()),
        }
    } else {
        let (name, what) = if geographic {
            ("degree", "angular")
        } else {
            ("metre", "linear")
        };
        Unit {
            name: name.into(),
            factor: 1.0,
            from: format!("no key, code or side file: the file names no {what} unit, and GDAL assumes this one"),
        }
    };
    let vertical = match (named(k.vertical_type), k.vertical_units) {
        (None, None) => None,
        (c, u) => {
            let e = c
                .map(|c| registry_crs(c, Kind::Vertical, "VerticalCSType"))
                .transpose()?;
            let label = e.map_or("vertical CRS".into(), |e| {
                format!("vertical CRS {}", e.label())
            });
            let unit = match u.or(e.map(|e| e.unit)) {
                Some(u) => {
                    let x = registry_unit(u, false, &format!("the {label}'s unit"))?;
                    Some((x.name.to_string(), x.factor))
                }
                None => None,
            };
            Some(Vertical {
                label,
                unit,
                down: e.is_some_and(|e| e.down),
            })
        }
    };
    let label = match entry {
        Some(e) => Some(format!("EPSG:{}", e.code)),
        None => k.citation.clone(),
    };
    Ok(Crs {
        label,
        geographic,
        horizontal,
        vertical,
    })
}

/// A factor to radians as degrees, to 12 digits (WKT's degree, 0.0174532925199433, is 1).
fn degrees(radians: f64) -> f64 {
    format!("{:.11e}", radians.to_degrees())
        .parse()
        .unwrap_or(f64::NAN)
}

/// The CRS that WKT describes; `source` names where the WKT comes from ("the PAM
/// sidecar's SRS", "FILE.prj"). Its horizontal unit is its UNIT's, its vertical part's
/// unit and axis direction those of its VERT_CS.
pub fn from_wkt(text: &str, source: &str) -> Result<Crs, String> {
    let root =
        wkt::parse(text).map_err(|e| format!("{source} is not WKT that can be read: {e}"))?;
    let (h, v) = wkt::parts(&root);
    let h = h.ok_or_else(|| format!("{source} names no projected or geographic CRS"))?;
    let geographic = wkt::is_geographic(h);
    if !geographic && h.keyword.starts_with("GEOD") {
        return Err(format!("{source} is a geocentric CRS, not a map's"));
    }
    let horizontal = match h.unit() {
        Some((name, factor)) if factor > 0.0 && factor.is_finite() => Unit {
            name,
            factor: if geographic { degrees(factor) } else { factor },
            from: source.to_string(),
        },
        Some((name, _)) => return Err(format!("{source}: the unit '{name}' has no usable factor")),
        None => Unit {
            name: if geographic { "degree" } else { "metre" }.into(),
            factor: 1.0,
            from: format!("{source}, which names no unit: assumed, as GDAL assumes it"),
        },
    };
    let vertical = v.map(|v| Vertical {
        label: format!(
            "vertical CRS {} ({source})",
            v.authority()
                .or(v.name().map(String::from))
                .unwrap_or_default()
        ),
        unit: v.unit().filter(|u| u.1 > 0.0 && u.1.is_finite()),
        down: v.axis_down(),
    });
    Ok(Crs {
        label: h.authority().or(h.name().map(String::from)),
        geographic,
        horizontal,
        vertical,
    })
}

impl Crs {
    /// Metres between sample centres `[x, y]` for a pixel of `a` × `f` CRS units whose
    /// centre row lies at `centre_y` (a latitude in the CRS's unit, if geographic).
    pub fn cell(&self, a: f64, f: f64, centre_y: f64) -> Result<[f64; 2], String> {
        let u = self.horizontal.factor;
        if self.geographic {
            let lat = centre_y * u;
            if !(-90.0..=90.0).contains(&lat) {
                return Err(format!(
                    "geographic raster centred at latitude {lat}°, beyond ±90°"
                ));
            }
            let (per_lat, per_lon) = metres_per_degree(lat);
            Ok([a * u * per_lon, f.abs() * u * per_lat])
        } else {
            Ok([a * u, f.abs() * u])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(model: u16, code: u16, units: Option<u16>) -> GeoKeys {
        GeoKeys {
            model_type: Some(model),
            projected_type: (model == 1).then_some(code),
            geographic_type: (model == 2).then_some(code),
            linear_units: units.filter(|_| model == 1),
            angular_units: units.filter(|_| model == 2),
            ..GeoKeys::default()
        }
    }

    #[test]
    fn the_code_gives_the_unit_where_no_key_does() {
        let c = from_keys(&keys(1, 2227, None)).unwrap();
        assert_eq!(c.horizontal.name, "US survey foot");
        assert!(
            c.horizontal.from.starts_with("ProjectedCSType EPSG:2227"),
            "{c:?}"
        );
        assert_eq!(
            c.cell(100.0, -100.0, 0.0).unwrap(),
            [100.0 * c.horizontal.factor; 2]
        );
        // The key wins over the code.
        let k = from_keys(&keys(1, 2227, Some(9001))).unwrap();
        assert_eq!(
            (k.horizontal.factor, k.horizontal.name.as_str()),
            (1.0, "metre")
        );
        // Grads: 0.9° each.
        let g = from_keys(&keys(2, 4807, None)).unwrap();
        assert_eq!(g.horizontal.factor, 0.9);
        let (per_lat, _) = metres_per_degree(45.0);
        assert_eq!(
            g.cell(0.001, -0.001, 50.0).unwrap()[1],
            0.001 * 0.9 * per_lat
        );
        assert!(g.cell(1.0, 1.0, 101.0).unwrap_err().contains("beyond"));
        // User-defined: metres assumed.
        let u = from_keys(&keys(1, 32767, None)).unwrap();
        assert!(
            u.horizontal.from.starts_with("no key, code or side file"),
            "{u:?}"
        );
    }

    #[test]
    fn unknown_or_mismatched_codes_are_refused_naming_them() {
        let e = from_keys(&keys(1, 1234, None)).unwrap_err();
        assert!(e.contains("EPSG:1234") && e.contains("registry"), "{e}");
        let e = from_keys(&keys(1, 4326, None)).unwrap_err();
        assert!(e.contains("geographic CRS, not a projected"), "{e}");
        let e = from_keys(&keys(1, 32611, Some(9102))).unwrap_err();
        assert!(e.contains("EPSG unit 9102") && e.contains("length"), "{e}");
    }

    #[test]
    fn a_vertical_code_gives_its_unit_and_direction() {
        let mut k = keys(1, 32611, None);
        k.vertical_type = Some(5715);
        let v = from_keys(&k).unwrap().vertical.unwrap();
        assert!(v.down && v.unit == Some(("metre".into(), 1.0)), "{v:?}");
        k.vertical_type = Some(6360);
        let v = from_keys(&k).unwrap().vertical.unwrap();
        assert!(!v.down && v.unit.as_ref().unwrap().0 == "US survey foot");
        k.vertical_type = Some(32611);
        assert!(from_keys(&k)
            .unwrap_err()
            .contains("projected CRS, not a vertical"));
    }

    #[test]
    fn wkt_gives_the_unit_and_says_where_from() {
        let w = r#"PROJCS["x",GEOGCS["g",DATUM["d",SPHEROID["s",1,1]],PRIMEM["p",0],UNIT["degree",0.0174532925199433]],UNIT["foot",0.3048],AUTHORITY["EPSG","2222"]]"#;
        let c = from_wkt(w, "the PAM sidecar's SRS").unwrap();
        assert_eq!(
            (c.horizontal.factor, c.label.as_deref()),
            (0.3048, Some("EPSG:2222"))
        );
        assert_eq!(c.horizontal.from, "the PAM sidecar's SRS");
        let g = from_wkt(
            r#"GEOGCS["g",DATUM["d",SPHEROID["s",1,1]],UNIT["degree",0.0174532925199433]]"#,
            "a",
        )
        .unwrap();
        assert_eq!((g.geographic, g.horizontal.factor), (true, 1.0));
        assert!(from_wkt("PROJCS[", "x.prj")
            .unwrap_err()
            .starts_with("x.prj is not WKT"));
    }
}
