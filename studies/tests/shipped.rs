//! Every study file shipped in studies/studies/ is valid (checked, not run).

mod common;
use common::*;

#[test]
fn every_shipped_study_file_checks() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("studies/studies") {
        let path = entry.expect("an entry").path();
        if path.extension().is_some_and(|e| e == "yaml") {
            let r = rodr_study(&[path.to_str().expect("path"), "--check"]);
            assert_eq!(r.code, Some(0), "{}: {}", path.display(), r.stderr);
            assert!(r.stdout.contains("all valid"), "{}", r.stdout);
            n += 1;
        }
    }
    assert!(n >= 5, "only {n} study files");
}
