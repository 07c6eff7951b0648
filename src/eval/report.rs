//! The printed tables (like the paper's Tables 2 and 3, and the tracking table) and the JSON
//! reports.

use std::fmt::Write;

use super::metrics::ClassMetrics;
use super::sweep::SweepReport;
use super::tracks::{TrackMetrics, TracksReport};
use super::EvalReport;

fn opt(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) => format!("{x:.decimals$}"),
        None => "-".into(),
    }
}

fn eval_row(out: &mut String, name: &str, m: &ClassMetrics) {
    // Writing to a String cannot fail.
    let _ = writeln!(
        out,
        "{:<20} {:>7} {:>15} {:>8} {:>7} {:>14} {:>5} {:>13} {:>6}",
        name,
        m.entries,
        opt(m.dist_error_m, 3),
        format!("{:.3}", m.mean_iou),
        format!("{:.3}", m.precision50),
        m.fp,
        m.empty_masks,
        opt(m.yaw_error_deg, 1),
        opt(m.iou_3d, 3),
    );
}

/// The per-class table, like the paper's Table 3, with an Overall row and our added columns.
pub fn eval_table(report: &EvalReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<20} {:>7} {:>15} {:>8} {:>7} {:>14} {:>5} {:>13} {:>6}",
        "Class",
        "Entries",
        "Dist. Error (m)",
        "Mean IoU",
        "Prec@50",
        "FP (IoU < 0.5)",
        "Empty",
        "Yaw err (deg)",
        "3D IoU"
    );
    for (name, m) in &report.per_class {
        eval_row(&mut out, name, m);
    }
    eval_row(&mut out, "Overall", &report.overall);
    out
}

/// The grid table, like the paper's Table 2 (overall numbers per grid point).
pub fn sweep_table(report: &SweepReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>10} {:>8} {:>9} {:>8} {:>7} {:>14} {:>5} {:>15}",
        "Resolution",
        "Height %",
        "Ignore BG",
        "Mean IoU",
        "Prec@50",
        "FP (IoU < 0.5)",
        "Empty",
        "Dist. Error (m)"
    );
    for row in &report.grid {
        let m = &row.report.overall;
        let _ = writeln!(
            out,
            "{:>10} {:>8} {:>9} {:>8.3} {:>7.3} {:>14} {:>5} {:>15}",
            row.resolution,
            row.max_height_percentage,
            if row.ignore_bg { "True" } else { "False" },
            m.mean_iou,
            m.precision50,
            m.fp,
            m.empty_masks,
            opt(m.dist_error_m, 3),
        );
    }
    out
}

fn tracks_row(out: &mut String, name: &str, m: &TrackMetrics) {
    let _ = writeln!(
        out,
        "{:<20} {:>6} {:>8} {:>6} {:>6} {:>9} {:>11} {:>13}",
        name,
        m.gt_tracks,
        m.gt_track_frames,
        opt(m.mota, 3),
        opt(m.idf1, 3),
        opt(m.id_switches_per_100, 2),
        opt(m.velocity_error_moving_mps, 3),
        opt(m.velocity_error_standing_mps, 3),
    );
}

/// The tracking table (`eval --tracks`), per class with an Overall row.
pub fn tracks_table(report: &TracksReport) -> String {
    let mut out = String::from("Tracks:\n");
    let _ = writeln!(
        out,
        "{:<20} {:>6} {:>8} {:>6} {:>6} {:>9} {:>11} {:>13}",
        "Class", "Tracks", "Frames", "MOTA", "IDF1", "IDsw/100", "v err mov.", "v err stand."
    );
    for (name, m) in &report.per_class {
        tracks_row(&mut out, name, m);
    }
    tracks_row(&mut out, "Overall", &report.overall);
    out
}
