//! The page: one HTML file with its style, script and data inside (no network, no CDN, no
//! external font), so that it opens from disk in any current browser.

use super::page::PageData;

const TEMPLATE: &str = include_str!("assets/viewer.html");
const STYLE: &str = include_str!("assets/viewer.css");
const SCRIPT: &str = include_str!("assets/viewer.js");

/// The page with `data` inline.
pub fn render(data: &PageData) -> Result<String, serde_json::Error> {
    Ok(fill(&data.title, &script_safe_json(&serde_json::to_string(data)?)))
}

/// The served page: no data inside, the script fetches it.
pub fn served(title: &str) -> String {
    fill(title, "null")
}

/// Put the pieces into the template's `{{NAME}}` slots in one pass, so that nothing inserted
/// (a script that mentions a slot's name) is filled again.
fn fill(title: &str, data: &str) -> String {
    let title = escape_html(title);
    let mut out = String::with_capacity(TEMPLATE.len() + STYLE.len() + SCRIPT.len() + data.len());
    let mut rest = TEMPLATE;
    while let Some(open) = rest.find("{{") {
        out.push_str(&rest[..open]);
        let after = &rest[open + 2..];
        let Some(close) = after.find("}}") else {
            out.push_str(&rest[open..]);
            rest = "";
            break;
        };
        match &after[..close] {
            "TITLE" => out.push_str(&title),
            "STYLE" => out.push_str(STYLE),
            "SCRIPT" => out.push_str(SCRIPT),
            "DATA" => out.push_str(data),
            other => {
                out.push_str("{{");
                out.push_str(other);
                out.push_str("}}");
            }
        }
        rest = &after[close + 2..];
    }
    out.push_str(rest);
    out
}

/// JSON that can sit inside a `<script>` element: no `<` can close it or open a comment.
fn script_safe_json(json: &str) -> String {
    json.replace('<', "\\u003c")
}

fn escape_html(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(title: &str) -> PageData {
        PageData {
            format: super::super::page::FORMAT,
            title: title.to_string(),
            warnings: Vec::new(),
            traces: Vec::new(),
            episodes: Some(Default::default()),
            selected: 0,
        }
    }

    #[test]
    fn the_page_is_self_contained() {
        let page = render(&data("t")).unwrap();
        for slot in ["{{TITLE}}", "{{STYLE}}", "{{SCRIPT}}", "{{DATA}}"] {
            assert!(!page.contains(slot), "{slot} left in the page");
        }
        assert!(page.contains(r#"id="brooks-data""#));
        // Nothing fetched from elsewhere: no URL of another host, no external script or style.
        for outside in ["http://", "https://", "<link", "src=\"", "@import", "url("] {
            assert!(!page.contains(outside), "the page refers outside itself: {outside}");
        }
    }

    #[test]
    fn data_cannot_close_its_script_element() {
        let page = render(&data("</script><b>")).unwrap();
        let inline = page.split(r#"id="brooks-data">"#).nth(1).unwrap();
        let json = inline.split("</script>").next().unwrap();
        let back: serde_json::Value = serde_json::from_str(json).unwrap();
        assert_eq!(back["title"], "</script><b>");
        assert!(
            page.contains("&lt;/script&gt;&lt;b&gt;"),
            "the title is escaped in HTML"
        );
    }
}
