//! The output folder's rules, on folders made for each test.

use super::*;

#[test]
fn replaces_an_earlier_report_whole() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    claim(&out, &[])
        .unwrap()
        .write(&[("a.txt".into(), b"one".to_vec())])
        .unwrap();
    claim(&out, &[])
        .unwrap()
        .write(&[("sub/b.txt".into(), b"two".to_vec())])
        .unwrap();
    assert!(!out.join("a.txt").exists());
    assert_eq!(std::fs::read(out.join("sub/b.txt")).unwrap(), b"two");
    let leftovers: Vec<_> = std::fs::read_dir(root.path()).unwrap().collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
}

#[test]
fn refuses_what_it_did_not_write() {
    let root = tempfile::tempdir().unwrap();
    let thesis = root.path().join("thesis");
    std::fs::create_dir(&thesis).unwrap();
    std::fs::write(thesis.join("thesis.tex"), "x").unwrap();
    let e = claim(&thesis, &[]).unwrap_err().to_string();
    assert!(
        e.contains("thesis.tex") && e.contains("not a demverify report"),
        "{e}"
    );
    assert!(!root.path().join(".thesis.lock").exists());

    let report = root.path().join("report");
    claim(&report, &[])
        .unwrap()
        .write(&[("results.json".into(), b"{}".to_vec())])
        .unwrap();
    std::fs::write(report.join("notes.txt"), "mine").unwrap();
    let e = claim(&report, &[]).unwrap_err().to_string();
    assert!(e.contains("notes.txt"), "{e}");

    let file = root.path().join("afile.txt");
    std::fs::write(&file, "x").unwrap();
    assert!(claim(&file, &[]).unwrap_err().to_string().contains("is a file"));

    let cases = root.path().join("cases");
    std::fs::create_dir(&cases).unwrap();
    let case = cases.join("a.toml");
    std::fs::write(&case, "x").unwrap();
    assert!(claim(&cases, std::slice::from_ref(&case))
        .unwrap_err()
        .to_string()
        .contains("case input"));
    assert!(claim(root.path(), &[case])
        .unwrap_err()
        .to_string()
        .contains("case input"));
    assert!(std::fs::read(thesis.join("thesis.tex")).is_ok());
}

#[test]
fn a_second_claim_is_refused_while_the_first_holds() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    let first = claim(&out, &[]).unwrap();
    let e = claim(&out, &[]).unwrap_err().to_string();
    assert!(e.contains("another demverify run"), "{e}");
    drop(first);
    claim(&out, &[]).unwrap();
}

#[test]
fn stale_staging_folders_are_removed() {
    let root = tempfile::tempdir().unwrap();
    let stale = root.path().join(".report.tmp-999999");
    std::fs::create_dir_all(stale.join("data/case")).unwrap();
    std::fs::write(stale.join("data/case/big.csv"), "x").unwrap();
    let keep = root.path().join(".report.tmp-notes");
    std::fs::create_dir(&keep).unwrap();
    let _claim = claim(&root.path().join("report"), &[]).unwrap();
    assert!(!stale.exists());
    assert!(keep.exists());
}

#[test]
fn links_are_followed_and_empty_folders_count() {
    let root = tempfile::tempdir().unwrap();
    let report = root.path().join("report");
    claim(&report, &[])
        .unwrap()
        .write(&[("results.json".into(), b"{}".to_vec())])
        .unwrap();
    let link = root.path().join("link");
    std::os::unix::fs::symlink(&report, &link).unwrap();
    claim(&link, &[]).unwrap();
    let dangling = root.path().join("dangling");
    std::os::unix::fs::symlink(root.path().join("nowhere"), &dangling).unwrap();
    assert!(claim(&dangling, &[])
        .unwrap_err()
        .to_string()
        .contains("missing target"));
    std::fs::create_dir_all(report.join("mydata/deeper")).unwrap();
    let e = claim(&report, &[]).unwrap_err().to_string();
    assert!(e.contains("mydata/deeper/"), "{e}");
}

#[test]
fn a_report_written_before_manifests_is_recognised() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    std::fs::create_dir_all(out.join("data/case")).unwrap();
    std::fs::write(
        out.join("results.json"),
        r#"{"schema": "demverify.results/1", "cases": [{"id": "case"}]}"#,
    )
    .unwrap();
    std::fs::write(out.join("data/case/run.csv"), "t [s]\n").unwrap();
    drop(claim(&out, &[]).unwrap());
    // A CSV of the user's outside the cases' folders makes it theirs.
    std::fs::create_dir_all(out.join("data/mine")).unwrap();
    std::fs::write(out.join("data/mine/thesis-data.csv"), "x\n").unwrap();
    assert!(claim(&out, &[])
        .unwrap_err()
        .to_string()
        .contains("thesis-data.csv"));
}
