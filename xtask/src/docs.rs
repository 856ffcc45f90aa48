//! Generated sections inside hand-written documents, between marker comments.

use std::path::Path;

/// Replaces the text between `<!-- generated:NAME:begin -->` and
/// `<!-- generated:NAME:end -->` in `path` with `body` (appending the markers if the
/// document has none), leaving the hand-written text around it alone.
pub fn write_section(path: &Path, name: &str, body: &str) -> Result<(), String> {
    let begin = format!("<!-- generated:{name}:begin -->");
    let end = format!("<!-- generated:{name}:end -->");
    let old = std::fs::read_to_string(path).unwrap_or_default();
    let new = replace_section(&old, &begin, &end, body);
    let tmp = path.with_extension("md.tmp");
    std::fs::write(&tmp, new).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("updated {}", path.display());
    Ok(())
}

fn replace_section(old: &str, begin: &str, end: &str, body: &str) -> String {
    let block = format!("{begin}\n{}\n{end}", body.trim_end());
    match (old.find(begin), old.find(end)) {
        (Some(a), Some(b)) if a < b => format!("{}{block}{}", &old[..a], &old[b + end.len()..]),
        _ if old.is_empty() => format!("{block}\n"),
        _ => format!("{}\n\n{block}\n", old.trim_end()),
    }
}

#[cfg(test)]
mod tests {
    use super::replace_section;

    #[test]
    fn keeps_the_text_around_the_section() {
        let doc = "intro\n<!-- b -->\nold\n<!-- e -->\noutro\n";
        assert_eq!(
            replace_section(doc, "<!-- b -->", "<!-- e -->", "new\n"),
            "intro\n<!-- b -->\nnew\n<!-- e -->\noutro\n"
        );
        assert_eq!(
            replace_section("", "<!-- b -->", "<!-- e -->", "x"),
            "<!-- b -->\nx\n<!-- e -->\n"
        );
        assert_eq!(
            replace_section("top", "<!-- b -->", "<!-- e -->", "x"),
            "top\n\n<!-- b -->\nx\n<!-- e -->\n"
        );
    }
}
