//! GDAL's side files beside a GeoTIFF, read the way GDAL reads them:
//!
//! - `FILE.tif.msk`, an external mask (written with `GDAL_TIFF_INTERNAL_MASK=NO`, e.g.
//!   `gdal_translate --config GDAL_TIFF_INTERNAL_MASK NO -mask 1`, or `gdaladdo` and
//!   `gdal_edit` on such a file): a TIFF of the image's size whose nonzero cells are
//!   valid. An internal mask wins over it, as in GDAL.
//! - `FILE.tif.aux.xml`, the PAM sidecar (written where GDAL cannot write the TIFF's own
//!   tags, e.g. `gdal_edit.py -ro -a_nodata … -scale … -offset …`): band 1's
//!   `<NoDataValue>`, which wins over the TIFF's own nodata as in GDAL, and `<Scale>`,
//!   `<Offset>` and `<UnitType>`, each used where the TIFF has none of its own (for these
//!   GDAL's order is the TIFF's tags, then the PAM's); and the dataset's `<GeoTransform>`,
//!   which wins over the TIFF's georeferencing as in GDAL, and its `<SRS>`, which wins
//!   over the TIFF's GeoKeys as in GDAL (its UNIT and AXIS read: [`super::crs::from_wkt`]).
//! - A world file, `FILE.tfw` (or `.tifw`, `.wld`, as GDAL looks for them): the
//!   transform, used only where neither the PAM nor the TIFF georeferences the image
//!   (GDAL's GTiff order: PAM, internal, TAB file, world file).
//! - `FILE.prj`, a CRS as WKT beside the world file: read only where neither the PAM nor
//!   the TIFF's keys name a CRS. GDAL's GTiff driver ignores it (gdalinfo reports no
//!   CRS); the loader reads its unit rather than assume metres (docs/model.md).

use std::path::{Path, PathBuf};

use super::crs::{self, Crs};
use super::geotiff_meta::{band_items, unescape};

/// The side files found beside a GeoTIFF.
#[derive(Clone, Debug, Default)]
pub struct Sidecars {
    /// The external mask's path and bytes.
    pub mask: Option<(PathBuf, Vec<u8>)>,
    /// Band 1's values in the PAM sidecar.
    pub pam: Pam,
    /// The PAM sidecar's `<GeoTransform>` (GDAL's six coefficients, corner-based).
    pub pam_geotransform: Option<[f64; 6]>,
    /// A world file (`FILE.tfw`, `.tifw` or `.wld`) and its transform as GDAL's six
    /// coefficients (corner-based).
    pub world: Option<(PathBuf, [f64; 6])>,
    /// The PAM sidecar's `<SRS>` (WKT): its path and text.
    pub pam_srs: Option<(PathBuf, String)>,
    /// A `.prj` beside the TIFF (WKT): its path and text.
    pub prj: Option<(PathBuf, String)>,
}

/// Band 1's values in a PAM sidecar (`.aux.xml`), as text.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pam {
    /// `<NoDataValue>`.
    pub nodata: Option<String>,
    /// `<Scale>`.
    pub scale: Option<String>,
    /// `<Offset>`.
    pub offset: Option<String>,
    /// `<UnitType>`.
    pub unit: Option<String>,
}

impl Sidecars {
    /// The side files beside `path` that exist: `path.msk` and `path.aux.xml`. One that
    /// exists but cannot be read is an error.
    pub fn beside(path: &Path) -> Result<Sidecars, String> {
        let with = |ext: &str| {
            let mut p = path.as_os_str().to_owned();
            p.push(ext);
            PathBuf::from(p)
        };
        let read = |p: &Path| -> Result<Option<Vec<u8>>, String> {
            match std::fs::read(p) {
                Ok(b) => Ok(Some(b)),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
                Err(e) => Err(format!("cannot read {}: {e}", p.display())),
            }
        };
        let msk = with(".msk");
        let mask = read(&msk)?.map(|b| (msk, b));
        let aux = with(".aux.xml");
        let mut pam_srs = None;
        let (pam, pam_geotransform) = match read(&aux)? {
            None => (Pam::default(), None),
            Some(b) => {
                let xml = String::from_utf8_lossy(&b);
                let gt = match element(&xml, "GeoTransform") {
                    None => None,
                    Some(t) => Some(numbers(t, ',').ok_or_else(|| {
                        format!("{}: its GeoTransform is not six numbers", aux.display())
                    })?),
                };
                pam_srs = element(&xml, "SRS")
                    .map(|t| unescape(t.trim()))
                    .filter(|t| !t.is_empty())
                    .map(|t| (aux.clone(), t));
                (parse_pam(&xml), gt)
            }
        };
        let mut world = None;
        for ext in ["tfw", "TFW", "tifw", "wld"] {
            let p = path.with_extension(ext);
            if let Some(b) = read(&p)? {
                let a = numbers(&String::from_utf8_lossy(&b), '\n').ok_or_else(|| {
                    format!("{}: a world file is six numbers, one a line", p.display())
                })?;
                world = Some((p, world_to_geotransform(a)));
                break;
            }
        }
        let prj = path.with_extension("prj");
        let prj = read(&prj)?.map(|b| (prj, String::from_utf8_lossy(&b).trim().to_string()));
        Ok(Sidecars {
            mask,
            pam,
            pam_geotransform,
            world,
            pam_srs,
            prj,
        })
    }
}

impl Sidecars {
    /// The side files' transform where GDAL takes it (GTiff's `GEOREF_SOURCES`: PAM,
    /// internal, TAB file, world file): the PAM's GeoTransform always, the world file's
    /// only where the TIFF has no georeferencing of its own (`internal` false).
    pub fn transform(&self, internal: bool) -> Option<[f64; 6]> {
        let world = || self.world.as_ref().filter(|_| !internal).map(|w| w.1);
        self.pam_geotransform.or_else(world)
    }

    /// The side files' CRS where GDAL takes it: the PAM's SRS always; a `.prj`'s only
    /// where the TIFF's keys name no CRS (`internal` false). None: the keys decide.
    pub fn crs(&self, internal: bool) -> Option<Result<Crs, String>> {
        if let Some((p, wkt)) = &self.pam_srs {
            let from = format!("the PAM sidecar's SRS ({})", p.display());
            return Some(crs::from_wkt(wkt, &from));
        }
        let (p, wkt) = self.prj.as_ref().filter(|_| !internal)?;
        Some(crs::from_wkt(wkt, &p.display().to_string()))
    }
}

/// Six numbers separated by `sep` (and white space), if that is what `text` holds.
fn numbers(text: &str, sep: char) -> Option<[f64; 6]> {
    let v: Vec<f64> = text
        .split(sep)
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().ok())
        .collect::<Option<_>>()?;
    v.try_into().ok()
}

/// A world file's lines (A, D, B, E, C, F: pixel sizes and rotations, then the centre of
/// the upper-left pixel) as GDAL's geotransform, which names the upper-left corner.
pub fn world_to_geotransform([a, d, b, e, c, f]: [f64; 6]) -> [f64; 6] {
    [c - 0.5 * a - 0.5 * b, a, b, f - 0.5 * d - 0.5 * e, d, e]
}

/// Band 1's values in a PAM document (`<PAMDataset><PAMRasterBand band="1">…`); what
/// is missing is `None`.
pub fn parse_pam(xml: &str) -> Pam {
    let Some(band) = band_one(xml) else {
        return Pam::default();
    };
    let value = |name: &str| element(band, name).map(|v| unescape(v.trim()));
    Pam {
        nodata: value("NoDataValue"),
        scale: value("Scale"),
        offset: value("Offset"),
        unit: value("UnitType").filter(|u| !u.is_empty()),
    }
}

/// The text of the `<PAMRasterBand band="1">` element.
fn band_one(xml: &str) -> Option<&str> {
    let mut rest = xml;
    while let Some(at) = rest.find("<PAMRasterBand") {
        rest = &rest[at..];
        let close = rest.find('>')?;
        let tag = &rest[..close];
        let body = &rest[close + 1..];
        let end = body.find("</PAMRasterBand>").unwrap_or(body.len());
        if tag.contains("band=\"1\"") {
            return Some(&body[..end]);
        }
        rest = &body[end..];
    }
    None
}

/// The text of the first `<name …>text</name>` in `xml`, outside any `<Metadata>`.
fn element<'a>(xml: &'a str, name: &str) -> Option<&'a str> {
    let Some(m) = xml.find("<Metadata") else {
        return element_in(xml, name);
    };
    let end = xml[m..]
        .find("</Metadata>")
        .map_or(xml.len(), |e| m + e + "</Metadata>".len());
    element_in(&xml[..m], name).or_else(|| element(&xml[end..], name))
}

fn element_in<'a>(xml: &'a str, name: &str) -> Option<&'a str> {
    let open = format!("<{name}");
    let mut rest = xml;
    while let Some(at) = rest.find(&open) {
        rest = &rest[at + open.len()..];
        // `<Scale>` is not `<ScaleX>`.
        if !rest.starts_with(['>', ' ', '\t', '\n', '\r']) {
            continue;
        }
        let close = rest.find('>')?;
        let body = &rest[close + 1..];
        let end = body.find(&format!("</{name}>"))?;
        return Some(&body[..end]);
    }
    None
}

/// GDAL's metadata XML with the PAM's scale, offset and unit added as band items where
/// the TIFF's own metadata has none of that role.
pub fn with_pam(metadata: Option<&str>, pam: &Pam) -> Option<String> {
    let have: Vec<String> = band_items(metadata.unwrap_or(""))
        .into_iter()
        .map(|(role, _)| role)
        .collect();
    let mut text = metadata.unwrap_or("").to_string();
    for (role, value) in [
        ("scale", &pam.scale),
        ("offset", &pam.offset),
        ("unittype", &pam.unit),
    ] {
        if let Some(v) = value.as_ref().filter(|_| !have.iter().any(|h| h == role)) {
            let v = v
                .replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;");
            text += &format!(
                "<Item name=\"{}\" sample=\"0\" role=\"{role}\">{v}</Item>",
                role.to_ascii_uppercase()
            );
        }
    }
    (!text.is_empty()).then_some(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_one_values_are_read_and_others_left() {
        let xml = r#"<PAMDataset>
  <PAMRasterBand band="2"><NoDataValue>5</NoDataValue></PAMRasterBand>
  <PAMRasterBand band="1">
    <Metadata><MDI key="Scale">9</MDI></Metadata>
    <NoDataValue le_hex_equiv="0000000000C0C3C0">-9.99900000000000E+03</NoDataValue>
    <Offset>100</Offset>
    <Scale>0.5</Scale>
    <UnitType>ft</UnitType>
  </PAMRasterBand>
</PAMDataset>"#;
        let p = parse_pam(xml);
        assert_eq!(p.nodata.as_deref(), Some("-9.99900000000000E+03"));
        assert_eq!(p.nodata.unwrap().parse::<f64>(), Ok(-9999.0));
        assert_eq!(
            (p.scale.as_deref(), p.offset.as_deref()),
            (Some("0.5"), Some("100"))
        );
        assert_eq!(p.unit.as_deref(), Some("ft"));
        assert_eq!(parse_pam("<PAMDataset/>"), Pam::default());
        let tiff =
            r#"<GDALMetadata><Item name="SCALE" sample="0" role="scale">2</Item></GDALMetadata>"#;
        let merged = with_pam(Some(tiff), &parse_pam(xml)).unwrap();
        let items = band_items(&merged);
        assert!(items.contains(&("scale".into(), "2".into())), "{items:?}");
        assert!(
            !items.contains(&("scale".into(), "0.5".into())),
            "{items:?}"
        );
        assert!(
            items.contains(&("offset".into(), "100".into())),
            "{items:?}"
        );
        assert!(
            items.contains(&("unittype".into(), "ft".into())),
            "{items:?}"
        );
        assert_eq!(with_pam(None, &Pam::default()), None);
    }
}
