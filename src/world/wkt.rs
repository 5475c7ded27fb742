//! What a CRS written as WKT (WKT1 as GDAL writes a PAM sidecar's `<SRS>` or a `.prj`,
//! or WKT2) says that the loader needs: whether it is projected or geographic, the unit
//! of its horizontal axes (UNIT, LENGTHUNIT, ANGLEUNIT), its vertical part's unit and the
//! direction of its axis (AXIS …, UP or DOWN), and its authority code.

/// One WKT element: `KEYWORD[arg, arg, …]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// The keyword, upper-cased.
    pub keyword: String,
    /// Its arguments.
    pub args: Vec<Arg>,
}

/// A WKT argument.
#[derive(Clone, Debug, PartialEq)]
pub enum Arg {
    /// A quoted text (quotes removed, `""` unescaped).
    Text(String),
    /// A number or an enumeration word (`EAST`, `down`).
    Word(String),
    /// A nested element.
    Node(Node),
}

/// Parses one WKT element; the error names what is wrong and where.
pub fn parse(text: &str) -> Result<Node, String> {
    let chars: Vec<char> = text.chars().collect();
    let mut at = 0;
    let node = element(&chars, &mut at, 0)?;
    skip_space(&chars, &mut at);
    if at != chars.len() {
        return Err(format!("unexpected text after the WKT at character {at}"));
    }
    Ok(node)
}

fn skip_space(c: &[char], at: &mut usize) {
    while *at < c.len() && c[*at].is_whitespace() {
        *at += 1;
    }
}

/// The deepest nesting read (a CRS in WKT nests a handful of levels).
const MAX_DEPTH: usize = 32;

fn element(c: &[char], at: &mut usize, depth: usize) -> Result<Node, String> {
    if depth > MAX_DEPTH {
        return Err(format!("the WKT nests deeper than {MAX_DEPTH} levels"));
    }
    skip_space(c, at);
    let start = *at;
    while *at < c.len() && (c[*at].is_ascii_alphanumeric() || c[*at] == '_') {
        *at += 1;
    }
    let keyword: String = c[start..*at]
        .iter()
        .collect::<String>()
        .to_ascii_uppercase();
    skip_space(c, at);
    if keyword.is_empty() || !matches!(c.get(*at), Some('[') | Some('(')) {
        return Err(format!(
            "a WKT keyword and '[' expected at character {start}"
        ));
    }
    let close = if c[*at] == '[' { ']' } else { ')' };
    *at += 1;
    let mut args = Vec::new();
    loop {
        skip_space(c, at);
        match c.get(*at) {
            None => return Err("the WKT ends inside an element".into()),
            Some(&ch) if ch == close && args.is_empty() => {
                *at += 1;
                break;
            }
            Some('"') => {
                *at += 1;
                let mut s = String::new();
                loop {
                    match c.get(*at) {
                        None => return Err("the WKT ends inside a quoted text".into()),
                        Some('"') if c.get(*at + 1) == Some(&'"') => {
                            s.push('"');
                            *at += 2;
                        }
                        Some('"') => {
                            *at += 1;
                            break;
                        }
                        Some(&ch) => {
                            s.push(ch);
                            *at += 1;
                        }
                    }
                }
                args.push(Arg::Text(s));
            }
            Some(_) => {
                let start = *at;
                while *at < c.len() && !matches!(c[*at], ',' | ']' | ')' | '[' | '(') {
                    *at += 1;
                }
                if matches!(c.get(*at), Some('[') | Some('(')) {
                    *at = start;
                    args.push(Arg::Node(element(c, at, depth + 1)?));
                } else {
                    let w: String = c[start..*at].iter().collect();
                    if w.trim().is_empty() {
                        return Err(format!("an empty WKT argument at character {start}"));
                    }
                    args.push(Arg::Word(w.trim().to_string()));
                }
            }
        }
        skip_space(c, at);
        match c.get(*at) {
            Some(',') => *at += 1,
            Some(&ch) if ch == close => {
                *at += 1;
                break;
            }
            _ => return Err(format!("',' or '{close}' expected at character {at}")),
        }
    }
    Ok(Node { keyword, args })
}

impl Node {
    /// The direct child elements with one of `keywords`.
    pub fn children<'a>(&'a self, keywords: &'a [&str]) -> impl Iterator<Item = &'a Node> {
        self.args.iter().filter_map(move |a| match a {
            Arg::Node(n) if keywords.contains(&n.keyword.as_str()) => Some(n),
            _ => None,
        })
    }

    /// The first direct child element with one of `keywords`.
    pub fn child(&self, keywords: &[&str]) -> Option<&Node> {
        self.args.iter().find_map(|a| match a {
            Arg::Node(n) if keywords.contains(&n.keyword.as_str()) => Some(n),
            _ => None,
        })
    }

    /// The element's name (its first argument, a text).
    pub fn name(&self) -> Option<&str> {
        match self.args.first() {
            Some(Arg::Text(t)) => Some(t),
            _ => None,
        }
    }

    /// The `n`th argument as a number.
    pub fn number(&self, n: usize) -> Option<f64> {
        match self.args.get(n) {
            Some(Arg::Word(w)) | Some(Arg::Text(w)) => w.trim().parse().ok(),
            _ => None,
        }
    }

    /// `AUTHORITY["EPSG","2227"]` (WKT1) or `ID["EPSG",2227]` (WKT2): `EPSG:2227`.
    pub fn authority(&self) -> Option<String> {
        let a = self.child(&["AUTHORITY", "ID"])?;
        let text = |i: usize| match a.args.get(i) {
            Some(Arg::Text(t)) | Some(Arg::Word(t)) => Some(t.clone()),
            _ => None,
        };
        Some(format!("{}:{}", text(0)?, text(1)?))
    }

    /// The unit of the CRS's axes: a direct UNIT / LENGTHUNIT / ANGLEUNIT child, else
    /// the first one inside its AXIS children (WKT2 puts units there): `(name, factor)`,
    /// the factor to metres or to radians as WKT gives it.
    pub fn unit(&self) -> Option<(String, f64)> {
        const UNITS: [&str; 3] = ["UNIT", "LENGTHUNIT", "ANGLEUNIT"];
        let from = |u: &Node| Some((u.name()?.to_string(), u.number(1)?));
        if let Some(u) = self.child(&UNITS) {
            return from(u);
        }
        if let Some(cs) = self.child(&["CS"]) {
            if let Some(u) = cs.child(&UNITS) {
                return from(u);
            }
        }
        self.children(&["AXIS"])
            .find_map(|a| a.child(&UNITS))
            .and_then(from)
    }

    /// Whether the first AXIS points down (`AXIS["Depth",DOWN]`, `AXIS["depth (D)",down]`).
    pub fn axis_down(&self) -> bool {
        self.child(&["AXIS"]).is_some_and(|a| {
            a.args
                .iter()
                .any(|x| matches!(x, Arg::Word(w) if w.eq_ignore_ascii_case("down")))
        })
    }
}

/// The parts of a CRS in WKT: `(horizontal, vertical)`, either absent. A compound CRS
/// gives both; a BOUNDCRS its source CRS's.
pub fn parts(root: &Node) -> (Option<&Node>, Option<&Node>) {
    const HORIZONTAL: [&str; 8] = [
        "PROJCS",
        "PROJCRS",
        "PROJECTEDCRS",
        "GEOGCS",
        "GEOGCRS",
        "GEOGRAPHICCRS",
        "GEODCRS",
        "GEODETICCRS",
    ];
    const VERTICAL: [&str; 4] = ["VERT_CS", "VERTCRS", "VERTICALCRS", "VERTCS"];
    let k = root.keyword.as_str();
    if HORIZONTAL.contains(&k) {
        (Some(root), None)
    } else if VERTICAL.contains(&k) {
        (None, Some(root))
    } else if k == "BOUNDCRS" {
        match root
            .child(&["SOURCECRS"])
            .and_then(|s| match s.args.first() {
                Some(Arg::Node(n)) => Some(n),
                _ => None,
            }) {
            Some(n) => parts(n),
            None => (None, None),
        }
    } else if k == "COMPD_CS" || k == "COMPOUNDCRS" {
        let mut h = None;
        let mut v = None;
        for a in &root.args {
            if let Arg::Node(n) = a {
                let (nh, nv) = parts(n);
                h = h.or(nh);
                v = v.or(nv);
            }
        }
        (h, v)
    } else {
        (None, None)
    }
}

/// Whether a horizontal CRS element is geographic (degrees or another angle).
pub fn is_geographic(n: &Node) -> bool {
    matches!(
        n.keyword.as_str(),
        "GEOGCS" | "GEOGCRS" | "GEOGRAPHICCRS" | "GEODCRS" | "GEODETICCRS"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const FT: &str = r#"COMPD_CS["NAD83 / California zone 3 (ftUS) + NAVD88 height (ftUS)",PROJCS["NAD83 / California zone 3 (ftUS)",GEOGCS["NAD83",DATUM["North_American_Datum_1983",SPHEROID["GRS 1980",6378137,298.257222101]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]]],PROJECTION["Lambert_Conformal_Conic_2SP"],PARAMETER["false_easting",6561666.667],UNIT["US survey foot",0.304800609601219,AUTHORITY["EPSG","9003"]],AXIS["Easting",EAST],AXIS["Northing",NORTH],AUTHORITY["EPSG","2227"]],VERT_CS["MSL depth",VERT_DATUM["Mean Sea Level",2005],UNIT["metre",1],AXIS["Depth",DOWN],AUTHORITY["EPSG","5715"]]]"#;

    #[test]
    fn wkt1_compound_gives_its_units_and_a_depth_axis() {
        let root = parse(FT).unwrap();
        let (h, v) = parts(&root);
        let (h, v) = (h.unwrap(), v.unwrap());
        assert!(!is_geographic(h));
        assert_eq!(h.unit(), Some(("US survey foot".into(), 0.304800609601219)));
        assert_eq!(h.authority().as_deref(), Some("EPSG:2227"));
        assert_eq!(v.unit(), Some(("metre".into(), 1.0)));
        assert!(v.axis_down());
        assert!(!h.axis_down());
    }

    #[test]
    fn wkt2_units_inside_axes_are_found() {
        let w = r#"GEOGCRS["NTF (Paris)",DATUM["x",ELLIPSOID["y",6378249.2,293.466021293627,LENGTHUNIT["metre",1]]],CS[ellipsoidal,2],AXIS["latitude",north,ORDER[1],ANGLEUNIT["grad",0.0157079632679489]],AXIS["longitude",east,ORDER[2],ANGLEUNIT["grad",0.0157079632679489]],ID["EPSG",4807]]"#;
        let root = parse(w).unwrap();
        let (h, v) = parts(&root);
        assert!(v.is_none() && is_geographic(h.unwrap()));
        assert_eq!(h.unwrap().unit(), Some(("grad".into(), 0.0157079632679489)));
        assert_eq!(h.unwrap().authority().as_deref(), Some("EPSG:4807"));
    }

    #[test]
    fn malformed_wkt_is_an_error_not_a_panic() {
        for bad in [
            "",
            "PROJCS",
            "PROJCS[\"a\"",
            "PROJCS[\"a\",]",
            "[1]",
            "A[1]]",
            "A[\"x",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
        let deep = "A[".repeat(100_000) + &"]".repeat(100_000);
        assert!(parse(&deep).unwrap_err().contains("deeper"));
        assert_eq!(
            parse(r#"A["say ""hi"""]"#).unwrap().name(),
            Some("say \"hi\"")
        );
    }
}
