//! `cellctl report --state DIR [--job N] [--objects DIR] [--out DIR]`: one self-contained
//! HTML page per job (image with the outline, the grasp with its C-space outline,
//! contacts and centre region, the hand at start and target, the procedure's timeline,
//! the journal excerpt). The page is `cellctl::report`'s; this module only picks the jobs.

use anyhow::{Context, Result, bail};
use clap::Args as ClapArgs;
use journal_store::ReadView;
use std::path::PathBuf;

/// Write one HTML report page per job of a journal and print each file's path.
///
/// Each page is readable offline: inline SVG, the object image embedded as a base64 PNG,
/// no external assets. The grasp drawing is recomputed from the journaled outline with the
/// cell's `[grasp]` settings; the page says whether it matches the journaled target.
#[derive(ClapArgs)]
#[command(after_help = "Examples:\n  cellctl report --state /tmp/cell\n  \
                        cellctl report --state /tmp/cell --job 2 --out /tmp/reports")]
pub struct Args {
    /// The cell configuration the jobs ran with ([grasp], [time_model], [camera], [cell] hand).
    #[arg(long, default_value = "config/cell.toml")]
    config: PathBuf,
    /// The state directory (the journal).
    #[arg(long)]
    state: PathBuf,
    /// Only this job (default: every job that has started).
    #[arg(long)]
    job: Option<u64>,
    /// The object images the journal's frames name (default: the folder of `[camera] path`).
    #[arg(long)]
    objects: Option<PathBuf>,
    /// Where to write the pages (default: STATE/reports).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let cfg = shared::CellConfig::load(&args.config)?;
    let objects = camera::actor::objects_dir(&cfg.camera, args.objects.clone());
    let out = args.out.clone().unwrap_or_else(|| args.state.join("reports"));
    let view =
        ReadView::open(&args.state).with_context(|| format!("reading the journal in {}", args.state.display()))?;
    let jobs = match args.job {
        Some(j) => vec![j],
        None => {
            let jobs = cellctl::report::started_jobs(&view.records);
            if jobs.is_empty() {
                bail!("{}: no job has started yet", args.state.display());
            }
            jobs
        }
    };
    for job in jobs {
        let path = cellctl::report::write_job_report(&args.config, &args.state, job, &objects, &out)
            .with_context(|| format!("the report of job {job}"))?;
        println!("{}", path.display());
    }
    // The pages are written (what the good records say helps find what went wrong), and
    // say first that the journal does not verify; the command fails all the same.
    if let Some(f) = &view.finding {
        bail!(
            "journal {}: {f}; the pages show its good records only ({} stored entries from there on are left out)",
            args.state.display(),
            view.bad_entries
        );
    }
    Ok(())
}
