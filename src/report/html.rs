//! What every HTML page the program writes shares: escaping, and the script that
//! says whether every image loaded.

/// `text` made safe for HTML content and for attribute values in either quote:
/// `& < > " '` become entities.
pub fn escape(text: &str) -> String {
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

/// The opening tag of every page's body: [`IMAGE_CHECK_SCRIPT`] replaces `pending`.
pub const BODY: &str = "<body data-images=\"pending\">";

/// The script every page ends with. Once the page has loaded, it sets the body's
/// `data-images` to `loaded N`, or to `broken K of N` with each broken image's
/// parent given the class `broken` (the pages outline those); an image counts as
/// loaded when it is complete with a non-zero natural width. The browser tests
/// read the attribute back.
pub const IMAGE_CHECK_SCRIPT: &str = r#"<script>
window.addEventListener("load", function () {
  var images = Array.prototype.slice.call(document.images);
  var broken = images.filter(function (img) { return !(img.complete && img.naturalWidth > 0); });
  broken.forEach(function (img) { img.parentNode.classList.add("broken"); });
  document.body.dataset.images = broken.length ? "broken " + broken.length + " of " + images.length
                                               : "loaded " + images.length;
});
</script>
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_character_that_can_end_text_or_an_attribute_is_escaped() {
        assert_eq!(escape("<a href=\"x\">&'</a>"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;");
        assert_eq!(escape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
        assert_eq!(escape("title='it''s'"), "title=&#39;it&#39;&#39;s&#39;");
        assert_eq!(escape("plain · ü × 3"), "plain · ü × 3");
    }
}
