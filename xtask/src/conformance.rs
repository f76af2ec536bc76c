//! `cargo xtask conformance`: runs the conformance suite (`cargo test -p
//! ssro-conformance`) and prints the numbers its tests recorded, per scene and backend.

use std::collections::BTreeMap;
use std::process::Command;

use anyhow::{bail, Context, Result};
use clap::Args;
use serde_json::Value;
use ssro_conformance::run::{baseline_path, metrics_dir};

/// Flags of `conformance`.
#[derive(Args, Clone, Debug)]
pub struct ConformanceArgs {
    /// Measure without comparing against the baseline, then write the measured
    /// agreement as the new `testdata/conformance-baseline.json`.
    #[arg(long)]
    pub record_baseline: bool,
    /// Extra arguments for the test harness (e.g. a test name filter).
    #[arg(trailing_var_arg = true)]
    pub filter: Vec<String>,
}

pub fn run(args: &ConformanceArgs) -> Result<()> {
    let dir = metrics_dir();
    if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("clearing {}", dir.display()))?;
    }
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.args(["test", "--release", "-p", "ssro-conformance", "--"])
        .args(&args.filter);
    if args.record_baseline {
        cmd.env("SSRO_RECORD_BASELINE", "1");
    }
    let status = cmd.status().context("running cargo test")?;

    // One row per case and backend, from the files the tests wrote.
    let mut rows: BTreeMap<(String, String), BTreeMap<String, Value>> = BTreeMap::new();
    for entry in std::fs::read_dir(&dir).into_iter().flatten() {
        let path = entry?.path();
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default()
            .to_owned();
        let parts: Vec<&str> = name.trim_end_matches(".json").rsplitn(3, '.').collect();
        // Hidden names are files still being written (`ssro_core::files::partial_path`).
        if parts.len() != 3 || !name.ends_with(".json") || name.starts_with('.') {
            continue;
        }
        let (kind, backend, case) = (parts[0], parts[1], parts[2]);
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&path)?)?;
        rows.entry((case.to_owned(), backend.to_owned()))
            .or_default()
            .insert(kind.to_owned(), v);
    }
    let num = |v: Option<&Value>| v.and_then(Value::as_f64);
    let fmt = |v: Option<f64>, scale: f64, prec: usize| {
        v.map_or("-".to_owned(), |x| format!("{:.*}", prec, x * scale))
    };
    println!(
        "\n| case | backend | agreement | false occ. | false vis. | IoU occ. | spec mismatch | frame vis. vs CPU | colour mismatch | SSRO ms | reference ms |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut recorded: BTreeMap<String, BTreeMap<String, f64>> = BTreeMap::new();
    for ((case, backend), m) in &rows {
        let acc = m.get("reference").map(|r| &r["accuracy"]);
        if let Some(a) = num(acc.and_then(|a| a.get("agreement"))) {
            // Rounded down to 4 decimals so that a rerun on the same machine passes.
            recorded
                .entry(case.clone())
                .or_default()
                .insert(backend.clone(), (a * 1e4).floor() / 1e4);
        }
        println!(
            "| {case} | {backend} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            fmt(num(acc.and_then(|a| a.get("agreement"))), 100.0, 2) + "%",
            fmt(num(acc.and_then(|a| a.get("false_occluded"))), 100.0, 2) + "%",
            fmt(num(acc.and_then(|a| a.get("false_visible"))), 100.0, 2) + "%",
            fmt(num(acc.and_then(|a| a.get("iou_occluded"))), 1.0, 3),
            fmt(num(m.get("spec").and_then(|s| s.get("mismatch"))), 100.0, 4) + "%",
            fmt(
                num(m
                    .get("frame")
                    .and_then(|f| f["frame"].get("visibility_agreement"))),
                100.0,
                3
            ) + "%",
            fmt(
                num(m.get("frame").and_then(|f| f.get("color_mismatch"))),
                100.0,
                3
            ) + "%",
            fmt(
                num(m.get("reference").and_then(|r| r.get("ssro_ms"))),
                1.0,
                1
            ),
            fmt(
                num(m.get("reference").and_then(|r| r.get("reference_ms"))),
                1.0,
                1
            ),
        );
    }
    if let Some(adapter) = rows
        .iter()
        .find(|((_, b), _)| b == "gpu")
        .and_then(|(_, m)| m.get("reference"))
        .and_then(|r| r["adapter"].as_str())
    {
        println!("\nGPU adapter: {adapter}. Times are single wall-clock measurements inside the test run, not benchmarks.");
    }
    if args.record_baseline {
        if !status.success() {
            bail!("the suite failed; no baseline recorded");
        }
        let path = baseline_path();
        let json = serde_json::to_string_pretty(&recorded)? + "\n";
        ssro_core::files::write_whole(&path, |tmp| std::fs::write(tmp, &json), |e| e)
            .with_context(|| format!("writing {}", path.display()))?;
        println!("recorded {}", path.display());
    }
    if !status.success() {
        bail!("the conformance suite failed");
    }
    Ok(())
}
