//! Damaged results are never trusted: a finished chunk or a shard's table whose values
//! were changed after it was written (a bool, an integer, a float and a string column,
//! and raw bit flips), a chunk copied from a campaign with another seed, and a garbled
//! `chunks/finished.json`. `--resume` redoes what does not match (saying which chunk and
//! why) and ends with the tables of an uninterrupted run, `merge` refuses (exit 2 naming
//! the file), `adcs-mc verify` fails (exit 2 naming the file) and passes on sound folders.

use crate::robust_support;

use adcs_mc::sim::parquet::read_frame;
use polars::prelude::*;
use robust_support::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// 16 runs of 200 s in 4 chunks of 4; two rates, so that the fit is written too.
const CAMPAIGN: &str = r#"{
  "name": "verify", "seed": 7, "runs_per_point": 8, "chunk_size": 4,
  "base": { "set": { "simulation.duration_s": 200 } },
  "grid": [ { "field": "initial.rate_deg_s", "values": [0.3, 15] } ],
  "dispersions": [ { "field": "initial.axis", "dist": "unit_vector" } ]
}"#;
/// The chunk the tests damage (runs 4-7).
const CHUNK: &str = "chunks/chunk-000000004-000000007.parquet";

fn campaign_file(dir: &Path, seed: u64) -> PathBuf {
    let f = dir.join(format!("verify-{seed}.json"));
    std::fs::write(
        &f,
        CAMPAIGN.replace("\"seed\": 7", &format!("\"seed\": {seed}")),
    )
    .unwrap();
    f
}

fn run(f: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    adcs(&campaign_args(f, out, extra), &[])
}

/// The uninterrupted campaign, its file, and the shards 1/2 and 2/2 of it.
struct Clean {
    file: PathBuf,
    out: PathBuf,
    shards: [PathBuf; 2],
}

fn clean() -> &'static Clean {
    static CLEAN: OnceLock<Clean> = OnceLock::new();
    CLEAN.get_or_init(|| {
        let dir = scratch("verify_clean");
        let file = campaign_file(&dir, 7);
        let out = dir.join("out");
        let o = run(&file, &out, &[]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let shards = [1, 2].map(|k| {
            let s = dir.join(format!("shard{k}"));
            let o = run(&file, &s, &["--shard", &format!("{k}/2")]);
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            s
        });
        Clean { file, out, shards }
    })
}

fn copy_dir(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// Rewrites the table `path` with one value of `column` (row 0) changed, keeping its
/// key-value metadata: a file that reads cleanly, with this campaign's identity, columns
/// and runs, and one wrong value (what a flipped bit that still decodes gives).
fn change_value(path: &Path, column: &str) {
    let mut df = read_frame(path).unwrap();
    let c = df.column(column).unwrap().as_materialized_series().clone();
    let changed: Series = match c.dtype() {
        DataType::Boolean => {
            let v: Vec<Option<bool>> = c.bool().unwrap().iter().collect();
            let mut v = v;
            v[0] = Some(!v[0].unwrap_or(false));
            Series::new(column.into(), v)
        }
        DataType::UInt32 => {
            let mut v: Vec<Option<u32>> = c.u32().unwrap().iter().collect();
            v[0] = Some(v[0].unwrap_or(0) ^ 1);
            Series::new(column.into(), v)
        }
        DataType::UInt64 => {
            let mut v: Vec<Option<u64>> = c.u64().unwrap().iter().collect();
            v[0] = Some(v[0].unwrap_or(0) ^ 1);
            Series::new(column.into(), v)
        }
        DataType::Float64 => {
            let mut v: Vec<Option<f64>> = c.f64().unwrap().iter().collect();
            v[0] = Some(f64::from_bits(v[0].unwrap_or(1.0).to_bits() ^ (1 << 40)));
            Series::new(column.into(), v)
        }
        DataType::String => {
            let mut v: Vec<Option<String>> = c
                .str()
                .unwrap()
                .iter()
                .map(|s| s.map(String::from))
                .collect();
            v[0] = Some(if v[0].as_deref() == Some("ok") {
                "error".into()
            } else {
                "ok".into()
            });
            Series::new(column.into(), v)
        }
        t => panic!("{column}: no change for type {t}"),
    };
    df.replace(column, changed.into()).unwrap();
    let kv: Vec<(String, String)> = adcs_mc::sim::parquet::read_kv_metadata(path)
        .unwrap()
        .into_iter()
        .filter(|(k, _)| k != "ARROW:schema")
        .map(|(k, v)| (k, v.unwrap_or_default()))
        .collect();
    let mut f = std::fs::File::create(path).unwrap();
    ParquetWriter::new(&mut f)
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(kv)))
        .finish(&mut df)
        .unwrap();
}

/// Flips bit `bit` of byte `at` of the file.
fn flip_bit(path: &Path, at: usize, bit: u8) {
    let mut b = std::fs::read(path).unwrap();
    b[at] ^= 1 << bit;
    std::fs::write(path, b).unwrap();
}

fn verify(dir: &Path) -> (Option<i32>, String) {
    let o = adcs(&["verify", dir.to_str().unwrap()], &[]);
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    (o.status.code(), text)
}

/// `--resume` on the damaged `dir` redoes the damaged chunk (saying so in a line that
/// names it and contains `why`) and ends with the uninterrupted tables; `verify` then
/// passes.
fn resume_redoes(dir: &Path, why: &str) {
    let c = clean();
    let o = run(&c.file, dir, &["--resume"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let line = err
        .lines()
        .find(|l| l.contains(CHUNK) && l.contains("its runs are done again"))
        .unwrap_or_else(|| panic!("no line names the redone chunk:\n{err}"));
    assert!(line.contains(why), "expected `{why}` in: {line}");
    assert_eq!(
        manifest(dir)["runs_executed"],
        4,
        "only the damaged chunk is redone"
    );
    for t in ["runs.parquet", "summary.parquet"] {
        same_table(&dir.join(t), &c.out.join(t));
    }
    let (code, text) = verify(dir);
    assert_eq!(code, Some(0), "{text}");
}

#[test]
fn verify_passes_on_sound_folders() {
    let c = clean();
    for (d, runs) in [(&c.out, 16), (&c.shards[0], 8), (&c.shards[1], 8)] {
        let (code, text) = verify(d);
        assert_eq!(code, Some(0), "{text}");
        assert!(
            text.contains("verified:") && text.contains(&format!("holds {runs} runs")),
            "{text}"
        );
    }
    let dir = scratch("verify_unfinished");
    let (code, text) = verify(&dir);
    assert_eq!(code, Some(2), "a folder without a manifest: {text}");
    assert!(text.contains("no manifest.json"), "{text}");
}

#[test]
fn a_changed_value_in_a_finished_chunk_is_redone_by_resume_and_fails_verify() {
    let c = clean();
    // A bool, an integer (u32 and u64), a float and a string column.
    for (k, column) in [
        "passed",
        "replicate",
        "simulation_seed",
        "final_rate_deg_s",
        "status",
    ]
    .iter()
    .enumerate()
    {
        let dir = scratch(&format!("verify_value_{k}"));
        let out = dir.join("out");
        copy_dir(&c.out, &out);
        change_value(&out.join(CHUNK), column);
        let (code, text) = verify(&out);
        assert_eq!(code, Some(2), "{column}: {text}");
        assert!(
            text.contains(CHUNK) && text.contains("SHA-256"),
            "{column}: {text}"
        );
        resume_redoes(&out, "SHA-256");
    }
}

#[test]
fn raw_bit_flips_in_a_chunk_are_redone_and_in_the_final_tables_fail_verify() {
    let c = clean();
    let len = std::fs::metadata(c.out.join(CHUNK)).unwrap().len() as usize;
    for (k, (at, bit)) in [(len / 5, 0u8), (len / 2, 3), (len - 20, 6)]
        .into_iter()
        .enumerate()
    {
        let dir = scratch(&format!("verify_flip_{k}"));
        let out = dir.join("out");
        copy_dir(&c.out, &out);
        flip_bit(&out.join(CHUNK), at, bit);
        let (code, text) = verify(&out);
        assert_eq!(code, Some(2), "{text}");
        assert!(text.contains(CHUNK), "{text}");
        // Whatever the flip does (an unreadable page, a changed value, a changed
        // footer), the chunk is not the one listed.
        resume_redoes(&out, "");
    }
    for (k, table) in ["runs.parquet", "summary.parquet"].into_iter().enumerate() {
        let dir = scratch(&format!("verify_final_{k}"));
        let out = dir.join("out");
        copy_dir(&c.out, &out);
        let column = if table == "runs.parquet" {
            "passed"
        } else {
            "passes"
        };
        change_value(&out.join(table), column);
        let (code, text) = verify(&out);
        assert_eq!(code, Some(2), "{text}");
        assert!(
            text.contains(&format!("{}: its SHA-256", out.join(table).display())),
            "{text}"
        );
    }
}

#[test]
fn a_chunk_of_a_campaign_with_another_seed_is_redone() {
    let c = clean();
    let dir = scratch("verify_seed");
    let other = dir.join("other");
    let o = run(&campaign_file(&dir, 8), &other, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // Copied alone: its checksum is not the one listed.
    let out = dir.join("out");
    copy_dir(&c.out, &out);
    std::fs::copy(other.join(CHUNK), out.join(CHUNK)).unwrap();
    resume_redoes(&out, "SHA-256");
    // Copied with its entry of the list: its identity is another campaign's.
    let out = dir.join("out2");
    copy_dir(&c.out, &out);
    std::fs::copy(other.join(CHUNK), out.join(CHUNK)).unwrap();
    let list = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("chunks/finished.json")).unwrap())
            .unwrap()
    };
    let mut mine = list(&out);
    mine["chunks"][1] = list(&other)["chunks"][1].clone();
    assert_eq!(mine["chunks"][1][0], 4, "the entry of runs 4-7");
    std::fs::write(out.join("chunks/finished.json"), mine.to_string()).unwrap();
    let (code, text) = verify(&out);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("another campaign"), "{text}");
    let o = run(&c.file, &out, &["--resume"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let line = err
        .lines()
        .find(|l| l.contains(CHUNK))
        .unwrap_or_else(|| panic!("the chunk is not named:\n{err}"));
    assert!(
        line.contains("written for another campaign or build"),
        "{line}"
    );
    assert_eq!(manifest(&out)["runs_executed"], 4, "{err}");
    for t in ["runs.parquet", "summary.parquet"] {
        same_table(&out.join(t), &c.out.join(t));
    }
}

#[test]
fn a_garbled_chunk_list_is_reported_with_what_is_done() {
    let c = clean();
    let dir = scratch("verify_list");
    let out = dir.join("out");
    copy_dir(&c.out, &out);
    let list = out.join("chunks/finished.json");
    let text = std::fs::read_to_string(&list).unwrap();
    std::fs::write(&list, &text[..text.len() / 2]).unwrap();
    let (code, v) = verify(&out);
    assert_eq!(code, Some(2), "{v}");
    assert!(v.contains("chunks/finished.json is damaged"), "{v}");
    let o = run(&c.file, &out, &["--resume"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("chunks/finished.json is damaged (not JSON")
            && err.contains("every chunk is done again"),
        "{err}"
    );
    assert_eq!(manifest(&out)["runs_executed"], 16);
    for t in ["runs.parquet", "summary.parquet"] {
        same_table(&out.join(t), &c.out.join(t));
    }
}

#[test]
fn a_damaged_manifest_is_reported_with_what_is_done() {
    let c = clean();
    let dir = scratch("verify_manifest");
    let out = dir.join("out");
    copy_dir(&c.out, &out);
    std::fs::write(out.join("manifest.json"), "{\"seed\": ").unwrap();
    let before = snapshot(&out);
    let o = run(&c.file, &out, &["--resume"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("manifest.json: not a manifest adcs-mc reads")
            && err.contains("--resume cannot tell which campaign")
            && err.contains("--force"),
        "{err}"
    );
    let m = dir.join("merged");
    let o = adcs(
        &["merge", out.to_str().unwrap(), "--out", m.to_str().unwrap()],
        &[],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("merge refuses this shard"), "{err}");
    assert!(!m.exists());
    let (code, text) = verify(&out);
    assert_eq!(code, Some(2), "{text}");
    assert_eq!(snapshot(&out), before, "nothing changed");
    let o = run(&c.file, &out, &["--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for t in ["runs.parquet", "summary.parquet"] {
        same_table(&out.join(t), &c.out.join(t));
    }
}

#[test]
fn merge_refuses_a_damaged_shard_naming_the_file() {
    let c = clean();
    let dir = scratch("verify_merge");
    let s1 = dir.join("shard1");
    let s2 = dir.join("shard2");
    let merge = |out: &str| {
        adcs(
            &[
                "merge",
                s1.to_str().unwrap(),
                s2.to_str().unwrap(),
                "--out",
                dir.join(out).to_str().unwrap(),
            ],
            &[],
        )
    };
    let chunk2 = "chunks/chunk-000000008-000000011.parquet";
    // A chunk, the shard's runs.parquet and its summary, each with one changed value,
    // and a garbled chunk list.
    type Damage<'a> = (&'a str, &'a dyn Fn(&Path));
    let damages: [Damage; 4] = [
        (chunk2, &|s: &Path| {
            change_value(&s.join(chunk2), "final_rate_deg_s")
        }),
        ("runs.parquet", &|s: &Path| {
            change_value(&s.join("runs.parquet"), "passed")
        }),
        ("summary.parquet", &|s: &Path| {
            change_value(&s.join("summary.parquet"), "passes")
        }),
        ("chunks/finished.json", &|s: &Path| {
            std::fs::write(s.join("chunks/finished.json"), "{\"chunks\": [[8, 12]]}").unwrap()
        }),
    ];
    for (k, (file, damage)) in damages.iter().enumerate() {
        copy_dir(&c.shards[0], &s1);
        copy_dir(&c.shards[1], &s2);
        damage(&s2);
        let out = format!("merged{k}");
        let o = merge(&out);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert!(
            err.contains(&s2.join(file).display().to_string()),
            "{file}: the message must name the file:\n{err}"
        );
        assert!(err.contains("--resume"), "{file}: {err}");
        assert!(
            !dir.join(&out).exists(),
            "{file}: a refused merge wrote {out}"
        );
        let (code, text) = verify(&s2);
        assert_eq!(code, Some(2), "{file}: {text}");
    }
    // Undamaged, the merge gives the unsharded tables and verifies.
    copy_dir(&c.shards[0], &s1);
    copy_dir(&c.shards[1], &s2);
    let o = merge("merged");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for t in ["runs.parquet", "summary.parquet"] {
        same_table(&dir.join("merged").join(t), &c.out.join(t));
    }
    let (code, text) = verify(&dir.join("merged"));
    assert_eq!(code, Some(0), "{text}");
}
