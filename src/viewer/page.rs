//! The viewer's page: the template `assets/viewer.html` filled with its title, its data
//! and the vendored plotly.js.

use super::PageData;

/// The page template; `{{TITLE}}`, `{{DATA}}` and `{{PLOTLY}}` mark where the title (as
/// HTML text), the data (JSON) and plotly.js go. Its script reads the data, draws the
/// scene and writes what it found (WebGL, script errors, the traces drawn) into the
/// elements `v-webgl`, `v-errors`, `v-plotted`, `v-flights`, `v-hits` (the collision
/// markers drawn) and `v-inview` (whether the start, the target and the flights' points
/// lie in the opening view, as plotly's camera projects them); `{{SIZE}}` gets the
/// page's size.
static TEMPLATE: &str = include_str!("../../assets/viewer.html");

/// plotly.js's gl3d bundle, minified (MIT; `assets/js/README.md` says where it is from).
static PLOTLY: &str = include_str!("../../assets/js/plotly-gl3d.min.js");

/// The vendored plotly.js's version.
pub const PLOTLY_VERSION: &str = "4.1.1";

/// `text` as HTML text (element content or a quoted attribute).
pub fn escape_html(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// JSON made safe inside a `<script>` element: every `<` (only ever inside a string) is
/// written `\u003c`, so neither `</script>` nor `<!--` can end or change the block.
pub fn escape_script_json(json: &str) -> String {
    json.replace('<', "\\u003c")
}

/// Fills `template`'s `{{NAME}}` markers from `values`; the values themselves are not
/// searched for markers. An unknown or unclosed marker is an error.
fn fill(template: &str, values: &[(&str, &str)]) -> Result<String, String> {
    let size = template.len() + values.iter().map(|v| v.1.len()).sum::<usize>();
    let mut out = String::with_capacity(size);
    let mut rest = template;
    while let Some(at) = rest.find("{{") {
        out.push_str(&rest[..at]);
        let after = &rest[at + 2..];
        let end = after
            .find("}}")
            .ok_or("the viewer template has an unclosed {{")?;
        let name = &after[..end];
        let value = values
            .iter()
            .find(|v| v.0 == name)
            .ok_or_else(|| format!("the viewer template names an unknown value {{{{{name}}}}}"))?;
        out.push_str(value.1);
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

/// The page of `data`: one self-contained HTML document, its footer stating its size.
pub fn html(data: &PageData) -> Result<String, String> {
    let json =
        serde_json::to_string(data).map_err(|e| format!("cannot encode the flights: {e}"))?;
    let json = escape_script_json(&json);
    let mark = "\u{1}SIZE\u{1}";
    let page = fill(
        TEMPLATE,
        &[
            ("TITLE", &escape_html(&data.title)),
            ("DATA", &json),
            ("PLOTLY", PLOTLY),
            ("SIZE", mark),
        ],
    )?;
    let mb = |n: usize| n as f64 / 1e6;
    let size = format!(
        "{:.2} MB: plotly.js {:.2} MB, the flights and terrain {:.0} kB",
        mb(page.len() - mark.len() + 60),
        mb(PLOTLY.len()),
        json.len() as f64 / 1e3
    );
    Ok(page.replacen(mark, &size, 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fill_replaces_markers_and_not_inside_values() {
        let out = fill("a{{X}}b{{Y}}c", &[("X", "{{Y}}"), ("Y", "2")]).unwrap();
        assert_eq!(out, "a{{Y}}b2c");
        assert!(fill("a{{Z}}", &[("X", "1")]).is_err());
        assert!(fill("a{{X", &[("X", "1")]).is_err());
    }

    #[test]
    fn script_json_cannot_close_its_block() {
        let json = serde_json::to_string(&serde_json::json!({"label": "</script><!--"})).unwrap();
        let safe = escape_script_json(&json);
        assert!(!safe.contains("</") && !safe.contains("<!--"));
        let back: serde_json::Value = serde_json::from_str(&safe).unwrap();
        assert_eq!(back["label"], "</script><!--");
    }

    #[test]
    fn the_template_holds_data_and_plotly_once_and_plotly_cannot_close_its_script() {
        assert!(TEMPLATE.contains("{{TITLE}}"));
        for marker in ["{{DATA}}", "{{PLOTLY}}"] {
            assert_eq!(TEMPLATE.matches(marker).count(), 1, "{marker}");
        }
        assert!(!PLOTLY.to_ascii_lowercase().contains("</script"));
        assert!(PLOTLY.contains(&format!("v{PLOTLY_VERSION}")));
    }
}
