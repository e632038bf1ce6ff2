//! The page's bytes, pinned: `report.html` of a fixed run folder must not change unless the
//! report is meant to change.
//!
//! The fixture `tests/fixtures/quick-run` is the small JSON, CSV and TOML files of
//! `ftfof run --quick --profile mst-m3f` (seed 1), with the manifest's per-stage output lists
//! cut to three entries; the large files (data set, model weights, comparison recordings,
//! Pareto table) are left out, so those sections show their "not available" notes, which are
//! pinned too. After an intended change of the page, print the new hash with
//! `cargo test -p ftfof-report --test golden -- --nocapture` and update [`PAGE_SHA256`].

use sha2::{Digest, Sha256};
use std::path::Path;

/// SHA-256 of the page built from the fixture.
const PAGE_SHA256: &str = "e86517af612aa6d34beebe8406f2c3569d24510ed45cd03b9ad9ddfc718f9c56";

fn hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn the_page_of_the_fixture_run_is_byte_identical() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/quick-run");
    let page = ftfof_report::build_report(&dir).unwrap();
    // One note names the missing model file by its absolute path (the model loader's I/O error
    // is not made relative to the run folder, unlike the other notes): replaced, so that the
    // hash does not depend on where the checkout lives.
    let page = page.replace(&dir.display().to_string(), "<RUN>");
    assert_eq!(
        page.matches("<RUN>").count(),
        1,
        "the absolute path leaks elsewhere"
    );
    let got = hex(page.as_bytes());
    println!(
        "report.html of the fixture: {} bytes, sha256 {got}",
        page.len()
    );
    // Every section is there, in order, with content from the fixture's files.
    let mut at = 0;
    for (id, _) in ftfof_report::SECTIONS {
        let p = page[at..]
            .find(&format!("<section id=\"{id}\">"))
            .unwrap_or_else(|| panic!("section {id} missing or out of order"));
        at += p;
    }
    assert!(page.contains("MST-M3F"));
    assert_eq!(got, PAGE_SHA256, "the page changed");
}
