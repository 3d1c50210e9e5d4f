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
