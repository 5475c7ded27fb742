//! What a GeoTIFF says about its heights and its CRS beyond the pixels: the GeoKeys this
//! loader reads (model and raster type, the CRS codes and their units, the citations, the
//! vertical CRS and its unit) and the band's scale, offset and unit from GDAL's metadata
//! (tag 42112, `GDAL_METADATA`), turned into the arithmetic that gives metres as GDAL
//! gives heights: `(raw · scale + offset) · metres per unit`; and the nodata value in the
//! samples' own type, as GDAL compares it ([`nodata_in_type`]).

use tiff::tags::Tag;

use super::epsg;

const GT_MODEL_TYPE: u16 = 1024;
const GT_RASTER_TYPE: u16 = 1025;
const GT_CITATION: u16 = 1026;
const GEOGRAPHIC_TYPE: u16 = 2048;
const GEOG_CITATION: u16 = 2049;
const GEOG_ANGULAR_UNITS: u16 = 2054;
const PROJECTED_CS_TYPE: u16 = 3072;
const PCS_CITATION: u16 = 3073;
const PROJ_LINEAR_UNITS: u16 = 3076;
const VERTICAL_CS_TYPE: u16 = 4096;
const VERTICAL_UNITS: u16 = 4099;

/// The GeoKeys this loader reads: short values and ASCII citations.
#[derive(Debug, Default)]
pub struct GeoKeys {
    /// GTModelTypeGeoKey: 1 projected, 2 geographic, 3 geocentric.
    pub model_type: Option<u16>,
    /// GTRasterTypeGeoKey: 1 pixel-is-area, 2 pixel-is-point.
    pub raster_type: Option<u16>,
    /// GeographicTypeGeoKey (EPSG code).
    pub geographic_type: Option<u16>,
    /// ProjectedCSTypeGeoKey (EPSG code).
    pub projected_type: Option<u16>,
    /// ProjLinearUnitsGeoKey (EPSG unit code).
    pub linear_units: Option<u16>,
    /// GeogAngularUnitsGeoKey (EPSG unit code).
    pub angular_units: Option<u16>,
    /// VerticalCSTypeGeoKey (EPSG code of the vertical CRS).
    pub vertical_type: Option<u16>,
    /// VerticalUnitsGeoKey (EPSG unit code).
    pub vertical_units: Option<u16>,
    /// The projected CRS's citation, else the first other one.
    pub citation: Option<String>,
}

/// Reads the GeoKeyDirectory (`dir`) with its ASCII parameters.
pub fn geo_keys(dir: &[u16], ascii: Option<&str>) -> Result<GeoKeys, String> {
    let mut k = GeoKeys::default();
    if dir.len() < 4 {
        return Err("corrupt GeoKeyDirectory (shorter than its header)".into());
    }
    let n = usize::from(dir[3]);
    if dir.len() < 4 + 4 * n {
        return Err("corrupt GeoKeyDirectory (fewer keys than it announces)".into());
    }
    for key in dir[4..4 + 4 * n].chunks(4) {
        let (id, location, count, value) = (key[0], key[1], key[2], key[3]);
        if location == 0 {
            let v = Some(value);
            match id {
                GT_MODEL_TYPE => k.model_type = v,
                GT_RASTER_TYPE => k.raster_type = v,
                GEOGRAPHIC_TYPE => k.geographic_type = v,
                PROJECTED_CS_TYPE => k.projected_type = v,
                PROJ_LINEAR_UNITS => k.linear_units = v,
                GEOG_ANGULAR_UNITS => k.angular_units = v,
                VERTICAL_CS_TYPE => k.vertical_type = v,
                VERTICAL_UNITS => k.vertical_units = v,
                _ => {}
            }
        } else if location == Tag::GeoAsciiParamsTag.to_u16()
            && matches!(id, GT_CITATION | PCS_CITATION | GEOG_CITATION)
        {
            if let Some(text) = ascii {
                let (start, end) = (usize::from(value), usize::from(value) + usize::from(count));
                if let Some(s) = text.get(start..end.min(text.len())) {
                    let s = s.trim_end_matches(['|', '\0']).trim();
                    if !s.is_empty() && (k.citation.is_none() || id == PCS_CITATION) {
                        k.citation = Some(s.to_string());
                    }
                }
            }
        }
    }
    Ok(k)
}

/// How raw samples become metres: `(raw · scale + offset) · metres_per_unit`, negated
/// where the file holds depths and the config asks for them as heights.
#[derive(Clone, Debug, PartialEq)]
pub struct Heights {
    /// The band's scale (GDAL_METADATA `SCALE`), 1 if none.
    pub scale: f64,
    /// The band's offset (GDAL_METADATA `OFFSET`), 0 if none.
    pub offset: f64,
    /// The vertical unit, as the file names it, if it names one (else metres are assumed).
    pub unit: Option<String>,
    /// Where the unit comes from: `band unit` or `vertical CRS EPSG:…`.
    pub unit_from: Option<String>,
    /// Metres per unit.
    pub metres_per_unit: f64,
    /// Whether the samples are depths (a vertical CRS whose axis points down), negated
    /// into heights (`[scenario] negate_depths`).
    pub depths_negated: bool,
}

impl Default for Heights {
    fn default() -> Self {
        Heights {
            scale: 1.0,
            offset: 0.0,
            unit: None,
            unit_from: None,
            metres_per_unit: 1.0,
            depths_negated: false,
        }
    }
}

impl Heights {
    /// The height in metres of a raw sample.
    pub fn metres(&self, raw: f64) -> f64 {
        let m = (raw * self.scale + self.offset) * self.metres_per_unit;
        if self.depths_negated {
            -m
        } else {
            m
        }
    }
}

/// The vertical part of a file's CRS, as [`super::crs`] resolves it.
#[derive(Clone, Debug, PartialEq)]
pub struct Vertical {
    /// "vertical CRS EPSG:6360", or where it is described.
    pub label: String,
    /// Its unit's name and metres per unit, if it names one.
    pub unit: Option<(String, f64)>,
    /// Whether its axis points down (a depth datum).
    pub down: bool,
}

/// Metres per unit of a band unit as GDAL writes it (`UNITTYPE`), if it is a length:
/// the usual spellings, else an EPSG length unit by its name or PROJ's short name.
pub fn metres_per_unit(name: &str) -> Option<f64> {
    match name.trim().to_ascii_lowercase().as_str() {
        "m" | "metre" | "metres" | "meter" | "meters" => Some(1.0),
        "km" | "kilometre" | "kilometres" | "kilometer" | "kilometers" => Some(1000.0),
        "cm" | "centimetre" | "centimetres" | "centimeter" | "centimeters" => Some(0.01),
        "ft" | "foot" | "feet" | "international foot" | "foot (international)" => Some(0.3048),
        "us survey foot" | "us survey feet" | "ftus" | "us-ft" | "ft-us" | "us_survey_foot"
        | "foot_us" => epsg::unit(9003).map(|u| u.factor),
        _ => epsg::length_unit_named(name).map(|u| u.factor),
    }
}

pub(super) fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    let len = tag[at..].find('"')?;
    Some(&tag[at..at + len])
}

/// The band-1 items of GDAL's metadata XML (`sample="0"`) that carry a role, by role:
/// `(role, value)`. As in GDAL, the role makes an item the band's scale, offset or unit;
/// an item merely named SCALE, OFFSET or UNITTYPE is plain metadata, and ignored.
pub(super) fn band_items(xml: &str) -> Vec<(String, String)> {
    let mut items = Vec::new();
    let mut rest = xml;
    while let Some(start) = rest.find("<Item") {
        rest = &rest[start..];
        let Some(close) = rest.find('>') else { break };
        let tag = &rest[..close];
        let body = &rest[close + 1..];
        let end = body.find("</Item>").unwrap_or(0);
        if attribute(tag, "sample") == Some("0") && !tag.ends_with('/') {
            if let Some(role) = attribute(tag, "role") {
                items.push((role.to_ascii_lowercase(), unescape(body[..end].trim())));
            }
        }
        rest = &body[end..];
    }
    items
}

/// The arithmetic from raw samples to metres, from GDAL's metadata (if any) and the
/// vertical part of the file's CRS. The band unit wins over the vertical CRS's, as in
/// GDAL; a unit this loader does not know is refused, and so are depths (a vertical
/// axis pointing down) unless `negate_depths` asks for them as heights.
pub fn heights(
    gdal_metadata: Option<&str>,
    vertical: Option<&Vertical>,
    negate_depths: bool,
) -> Result<Heights, String> {
    let mut h = Heights::default();
    for (role, value) in band_items(gdal_metadata.unwrap_or("")) {
        let number = || {
            value
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    format!("the band's {role} '{value}' (GDAL metadata) is not a number")
                })
        };
        match role.as_str() {
            "scale" => h.scale = number()?,
            "offset" => h.offset = number()?,
            "unittype" if !value.is_empty() => {
                h.metres_per_unit = metres_per_unit(&value).ok_or_else(|| {
                    format!(
                        "the band's unit '{value}' is not a length unit of the EPSG registry (m, ft, US survey foot, km, …); set it with gdal_edit.py -units m (or ft) if the heights are in one of those"
                    )
                })?;
                h.unit = Some(value.clone());
                h.unit_from = Some("band unit".into());
            }
            _ => {}
        }
    }
    if h.scale == 0.0 {
        return Err("the band's scale (GDAL metadata) is 0: every height would be the same".into());
    }
    if let Some(v) = vertical {
        if h.unit.is_none() {
            if let Some((name, m)) = &v.unit {
                h.metres_per_unit = *m;
                h.unit = Some(name.clone());
                h.unit_from = Some(v.label.clone());
            }
        }
        if v.down {
            if !negate_depths {
                return Err(format!(
                    "its {} measures depths (its axis points down), not heights; set negate_depths = true in [scenario] to fly over the depths negated, or convert them to heights with gdal_calc.py",
                    v.label
                ));
            }
            h.depths_negated = true;
        }
    }
    Ok(h)
}

/// A nodata value as GDAL compares it with samples of `bits` bits of TIFF SampleFormat
/// `format` (1 unsigned, 2 signed, 3 floating point).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TypedNodata {
    /// The value a sample equal to is nodata: the value rounded to `f32` for 32-bit
    /// floats, the value itself for 64-bit floats and for an integer type that holds it
    /// exactly; none for an integer type that cannot (a fraction, or beyond its range),
    /// which matches no sample.
    pub matches: Option<f64>,
    /// A sparse chunk's fill: the value converted to the samples' type (rounded to the
    /// nearest and clamped to its range for an integer type).
    pub fill: f64,
    /// Why the value matches no sample, when it does not.
    pub unmatched: Option<&'static str>,
    /// The bits of floating-point samples (32, 64), compared with GDAL's tolerance; none
    /// for integer samples, compared exactly.
    pub float_bits: Option<u16>,
}

impl TypedNodata {
    /// Whether sample `v` is nodata, as GDAL's nodata mask (GDALNoDataMaskBand) decides:
    /// an integer sample if it equals [`TypedNodata::matches`]; a floating-point one if
    /// it equals it or lies within GDAL's `ARE_REAL_EQUAL`, `|v − n| < FLT_EPSILON ·
    /// |v + n| · 2`, computed in the samples' own precision (about 4.8 · 10⁻⁷ relative:
    /// GDAL 3.6.2 masks a Float64 sample 4 · 10⁻⁷ off −9999.9, and not one 5 · 10⁻⁷ off).
    pub fn is_nodata(&self, v: f64) -> bool {
        let Some(n) = self.matches else {
            return false;
        };
        match self.float_bits {
            Some(32) => {
                let (a, b) = (v as f32, n as f32);
                a == b || (a - b).abs() < f32::EPSILON * (a + b).abs() * 2.0
            }
            Some(_) => v == n || (v - n).abs() < f64::from(f32::EPSILON) * (v + n).abs() * 2.0,
            None => v == n,
        }
    }
}

/// The nodata value `v` in the samples' own type, as GDAL compares it: GDAL's GTiff
/// reader compares `(float)nodata` with Float32 samples, so a nodata of −9999.9 (not a
/// float) still marks the −9999.9 its writer stored as a float; an integer type that
/// cannot hold the value has no sample equal to it.
pub fn nodata_in_type(v: f64, bits: u16, format: u16) -> TypedNodata {
    if format == 3 {
        let x = if bits == 32 { f64::from(v as f32) } else { v };
        return TypedNodata {
            matches: Some(x),
            fill: x,
            unmatched: None,
            float_bits: Some(bits),
        };
    }
    let (lo, hi) = match (format, bits) {
        (2, b) => (
            -(2f64.powi(i32::from(b) - 1)),
            2f64.powi(i32::from(b) - 1) - 1.0,
        ),
        (_, b) => (0.0, 2f64.powi(i32::from(b)) - 1.0),
    };
    let fill = if v.is_nan() {
        0.0
    } else {
        v.round().clamp(lo, hi)
    };
    let unmatched = if v.fract() != 0.0 || v.is_nan() {
        Some("a fraction")
    } else if v < lo || v > hi {
        Some("beyond the range of its type")
    } else {
        None
    };
    TypedNodata {
        matches: unmatched.is_none().then_some(v),
        fill,
        unmatched,
        float_bits: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gdal_metadata_gives_scale_offset_and_unit() {
        let xml = r#"<GDALMetadata>
  <Item name="OFFSET" sample="0" role="offset">100</Item>
  <Item name="SCALE" sample="0" role="scale">0.5</Item>
  <Item name="UNITTYPE" sample="0" role="unittype">ft</Item>
  <Item name="SCALE">7</Item>
</GDALMetadata>"#;
        let h = heights(Some(xml), None, false).unwrap();
        assert_eq!((h.scale, h.offset, h.metres_per_unit), (0.5, 100.0, 0.3048));
        // Items named like the roles but without one are plain band metadata, as in GDAL.
        let plain = r#"<GDALMetadata>
  <Item name="SCALE" sample="0">10</Item>
  <Item name="OFFSET" sample="0">5</Item>
  <Item name="UNITTYPE" sample="0">ft</Item>
</GDALMetadata>"#;
        let p = heights(Some(plain), None, false).unwrap();
        assert_eq!((p.scale, p.offset, p.metres_per_unit), (1.0, 0.0, 1.0));
        assert_eq!(p.unit, None);
        assert_eq!(h.unit.as_deref(), Some("ft"));
        let bad = xml.replace(">ft<", ">furlong<");
        let e = heights(Some(&bad), None, false).unwrap_err();
        assert!(e.contains("'furlong'"), "{e}");
    }

    #[test]
    fn kilometres_centimetres_and_international_feet_are_lengths() {
        assert_eq!(metres_per_unit("km"), Some(1000.0));
        assert_eq!(metres_per_unit("Centimetre"), Some(0.01));
        assert_eq!(metres_per_unit("foot (International)"), Some(0.3048));
        assert_eq!(
            metres_per_unit("Clarke's foot"),
            epsg::unit(9005).map(|u| u.factor)
        );
        assert_eq!(metres_per_unit("furlong"), None);
    }

    #[test]
    fn a_vertical_crs_gives_the_unit_and_depths_are_refused_or_negated() {
        let v = |unit: Option<(&str, f64)>, down| Vertical {
            label: "vertical CRS EPSG:6360".into(),
            unit: unit.map(|(n, m)| (n.to_string(), m)),
            down,
        };
        let feet = v(Some(("US survey foot", 0.3048006096012192)), false);
        let h = heights(None, Some(&feet), false).unwrap();
        assert_eq!(h.metres_per_unit, 0.3048006096012192);
        assert_eq!(h.unit_from.as_deref(), Some("vertical CRS EPSG:6360"));
        // The band's unit wins.
        let xml = r#"<Item name="UNITTYPE" sample="0" role="unittype">m</Item>"#;
        assert_eq!(
            heights(Some(xml), Some(&feet), false)
                .unwrap()
                .metres_per_unit,
            1.0
        );
        let depth = v(Some(("metre", 1.0)), true);
        let e = heights(Some(xml), Some(&depth), false).unwrap_err();
        assert!(e.contains("depths") && e.contains("negate_depths"), "{e}");
        assert!(!e.contains("-units"), "{e}");
        let d = heights(None, Some(&depth), true).unwrap();
        assert!(d.depths_negated);
        assert_eq!(d.metres(12.5), -12.5);
        assert_eq!(heights(None, None, false).unwrap(), Heights::default());
    }
}
