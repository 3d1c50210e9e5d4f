//! `harness report DIR`: a self-contained HTML page for a run (inline CSS, no scripts, no
//! network): per-task success with Wilson intervals and speed, and every episode with links to its
//! recording and video.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;

use crate::failure::Failure;

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// A run folder (from `harness run` or `harness merge`).
    pub dir: PathBuf,
    /// Where to write the page [default: DIR/report.html].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{:.1}%", 100.0 * v)
    } else {
        "-".to_string()
    }
}

fn num(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "-".to_string()
    }
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:2em;color:#222}\
table{border-collapse:collapse;margin:1em 0}th,td{padding:4px 10px;border-bottom:1px solid #ddd;\
text-align:left}th{background:#f4f4f4}td.n{text-align:right;font-variant-numeric:tabular-nums}\
.bar{position:relative;width:160px;height:12px;background:#eee}\
.bar .ci{position:absolute;top:0;height:12px;background:#b9d3f0}\
.bar .p{position:absolute;top:-2px;width:2px;height:16px;background:#1f5fa8}\
.ok{color:#1a7f37}.fail{color:#b42318}.meta{color:#555;font-size:0.9em}";

/// The risk analysis `harness risk` wrote to DIR/risk/, its plots inline; a pointer to the
/// command where the run has latents and no analysis yet; nothing otherwise.
fn risk_section(dir: &std::path::Path, records: &[results::EpisodeRecord]) -> String {
    use base64::Engine as _;
    let folder = dir.join("risk");
    let Ok(text) = std::fs::read_to_string(folder.join("risk.json")) else {
        if records.iter().any(|r| !r.latents.is_empty()) {
            return format!(
                "<h2>Risk analysis</h2><p class=\"meta\">This run recorded MinD's latents: \
                 <code>harness risk {}</code> analyses them and this page then shows it.</p>",
                escape(&dir.display().to_string())
            );
        }
        return String::new();
    };
    let Ok(report) = serde_json::from_str::<serde_json::Value>(&text) else {
        return "<h2>Risk analysis</h2><p class=\"fail\">risk/risk.json is not readable; run \
                harness risk again.</p>"
            .to_string();
    };
    let estimate = |v: &serde_json::Value, percent: bool| {
        let f = |key: &str| v[key].as_f64().unwrap_or(f64::NAN);
        let (value, low, high) = (f("value"), f("low"), f("high"));
        match (value.is_finite(), percent) {
            (false, _) => "-".to_string(),
            (true, true) => format!(
                "{:.0}% [{:.0}, {:.0}]",
                100.0 * value,
                100.0 * low,
                100.0 * high
            ),
            (true, false) => format!("{value:.2} [{low:.2}, {high:.2}]"),
        }
    };
    let mut html = format!(
        "<h2>Risk analysis</h2><p class=\"meta\">Predicting failure from what MinD computed in \
         an episode's first actions: {} episodes ({} successes, {} failures). Positive class: \
         failure. The paper's human judges recognised 74% of failures and 76% of successes from \
         LoDiff's videos. {}.</p><table><tr><th>before action</th><th>n success / failure</th>\
         <th>inputs</th><th>AUROC</th><th>failures recognised</th><th>successes recognised</th></tr>",
        report["episodes"],
        report["successes"],
        report["failures"],
        escape(report["predictor"].as_str().unwrap_or(""))
    );
    for h in report["horizons"].as_array().into_iter().flatten() {
        let n = format!("{} / {}", h["successes"], h["failures"]);
        let why = h["not_evaluated"].as_str().unwrap_or("");
        if !why.is_empty() {
            let _ = write!(
                html,
                "<tr><td class=\"n\">{}</td><td>{n}</td><td colspan=\"4\">not evaluated: {}</td></tr>",
                h["first_steps"],
                escape(why)
            );
        }
        for sc in h["scores"].as_array().into_iter().flatten() {
            let _ = write!(
                html,
                "<tr><td class=\"n\">{}</td><td>{n}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                h["first_steps"],
                escape(sc["label"].as_str().unwrap_or("")),
                estimate(&sc["auroc"], false),
                estimate(&sc["tpr"], true),
                estimate(&sc["tnr"], true)
            );
        }
    }
    html.push_str(
        "</table><p class=\"meta\">PCA of each latent, a point per HiDiff call: \
         <span class=\"ok\">green</span> calls of episodes that succeeded, \
         <span class=\"fail\">red</span> of episodes that failed; axes PC1 (horizontal) and PC2.</p><div>",
    );
    for p in report["panels"].as_array().into_iter().flatten() {
        let file = p["file"].as_str().unwrap_or("");
        let Ok(png) = std::fs::read(folder.join(file)) else {
            continue;
        };
        let explained = |i: usize| 100.0 * p["explained"][i].as_f64().unwrap_or(0.0);
        let _ = write!(
            html,
            "<figure style=\"display:inline-block;width:240px;vertical-align:top;margin:0 1em 1em 0\"><img alt=\"{}\" \
             src=\"data:image/png;base64,{}\" width=\"240\"><figcaption class=\"meta\">{} on {}: \
             {} calls ({} of failures); PC1 {:.0}%, PC2 {:.0}% of the variance; PC1's AUROC {}\
             </figcaption></figure>",
            escape(file),
            base64::engine::general_purpose::STANDARD.encode(png),
            escape(p["feature"].as_str().unwrap_or("")),
            escape(p["scope"].as_str().unwrap_or("")),
            p["calls"],
            p["failure_calls"],
            explained(0),
            explained(1),
            p["pc1_auroc"]
                .as_f64()
                .map_or("-".to_string(), |v| format!("{v:.2}")),
        );
    }
    html.push_str("</div>");
    html
}

pub fn report(args: ReportArgs) -> Result<(), Failure> {
    let run = crate::run::output::load(&args.dir)?;
    let records = crate::run::read_finished(&args.dir)?;
    let planned = crate::run::plan::plan(&run.config, run.shard)?;
    let records = crate::run::in_plan_order(records, &planned);
    let summary = results::Summary::of(&records);
    let c = &run.config;
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Run report: {}</title>\
         <style>{STYLE}</style></head><body><h1>Run report</h1>",
        escape(&c.tasks.join(", "))
    );
    let _ = write!(
        html,
        "<p class=\"meta\">policy <b>{}</b>; {} trials x {} run(s), base seed {}; {} of {} episodes \
         finished; started {}; harness {} (git {}), rapier3d {}, wgpu {}; {} ({} CPUs){}</p>",
        escape(c.policy.name()),
        c.trials,
        c.runs,
        c.seed,
        records.len(),
        planned.len(),
        escape(&run.started_utc),
        escape(&run.versions.harness),
        escape(&run.git_commit.chars().take(12).collect::<String>()),
        escape(&run.versions.rapier3d),
        escape(&run.versions.wgpu),
        escape(&run.machine.cpu_model),
        run.machine.cpus,
        run.adapter
            .as_ref()
            .map_or(String::new(), |a| format!("; rendered on {}", escape(&a.name)))
    );
    html.push_str(
        "<h2>Success per task</h2><table><tr><th>task</th><th>variation</th><th>n</th>\
         <th>successes</th><th>rate</th><th>Wilson 95%</th><th></th><th>runs mean &plusmn; std</th>\
         <th>loop Hz</th><th>policy Hz</th><th>errors</th></tr>",
    );
    for r in &summary.rows {
        let bar = format!(
            "<div class=\"bar\"><div class=\"ci\" style=\"left:{:.1}%;width:{:.1}%\"></div>\
             <div class=\"p\" style=\"left:{:.1}%\"></div></div>",
            100.0 * r.ci95_low,
            100.0 * (r.ci95_high - r.ci95_low),
            100.0 * if r.rate.is_finite() { r.rate } else { 0.0 }
        );
        let runs = if r.run_rates.len() > 1 {
            format!("{} &plusmn; {}", pct(r.run_mean), pct(r.run_std))
        } else {
            "-".to_string()
        };
        let _ = write!(
            html,
            "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td><td>[{}, {}]</td><td>{bar}</td><td>{runs}</td>\
             <td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
            escape(&r.task),
            escape(&r.variation),
            r.n,
            r.successes,
            pct(r.rate),
            pct(r.ci95_low),
            pct(r.ci95_high),
            num(r.median_control_hz, 1),
            num(r.median_policy_hz, 1),
            r.errors
        );
    }
    html.push_str(
        "</table><p class=\"meta\">Rates count episodes that succeeded at any step; the interval is \
         the Wilson score interval; loop Hz is the median of actions per second of the whole loop \
         (simulation, rendering, policy) per episode.</p>",
    );
    html.push_str(&risk_section(&args.dir, &records));
    html.push_str(
        "<h2>Episodes</h2><table><tr><th>task</th><th>variation</th><th>run</th><th>trial</th>\
         <th>seed</th><th>instruction</th><th>outcome</th><th>steps</th><th>sim s</th>\
         <th>recording</th><th>video</th></tr>",
    );
    for e in &records {
        let outcome = match e.status {
            results::Status::Ok => "<span class=\"ok\">success</span>".to_string(),
            results::Status::Timeout => "<span class=\"fail\">no success</span>".to_string(),
            results::Status::Error => {
                format!("<span class=\"fail\">error: {}</span>", escape(&e.error))
            }
        };
        let link = |path: &str, label: &str| {
            if path.is_empty() {
                "-".to_string()
            } else {
                format!("<a href=\"{}\">{label}</a>", escape(path))
            }
        };
        let _ = write!(
            html,
            "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td><td>{}</td><td>{outcome}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{:.2}</td><td>{}</td><td>{}</td></tr>",
            escape(&e.task),
            escape(&e.variation),
            e.run,
            e.trial,
            e.seed,
            escape(&e.instruction),
            e.steps,
            e.sim_time_s,
            link(&e.recording, "MCAP"),
            link(&e.video, "GIF"),
        );
    }
    html.push_str("</table></body></html>\n");
    let out = args.out.unwrap_or_else(|| args.dir.join("report.html"));
    std::fs::write(&out, html).map_err(|e| Failure::io(&out, e))?;
    println!("{}", out.display());
    Ok(())
}
