//! The paper's parameter sensitivity grid (Table 2): `resolution` 1, 10, 100 x
//! `max_height_percentage` 5, 10 x `ignore_bg` false, true, scored on one pass over the frames
//! (each frame read once, every grid point evaluated on it).

use serde::Serialize;

use super::{
    for_each_gt_frame, gt_class_table, ClassAccumulators, EvalError, EvalReport, Scorer, Selection,
    WalkStats,
};
use crate::geometry::PoseMode;
use crate::hdf::HdfParams;
use crate::perception::{Compiled, Settings};
use crate::recording::Dataset;

/// The paper's grid, in Table 2's row order.
pub fn paper_grid() -> Vec<HdfParams> {
    let mut grid = Vec::with_capacity(12);
    for resolution in [1.0, 10.0, 100.0] {
        for max_height_percentage in [5.0, 10.0] {
            for ignore_bg in [false, true] {
                grid.push(HdfParams {
                    resolution,
                    max_height_percentage,
                    ignore_bg,
                });
            }
        }
    }
    grid
}

/// One grid point's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    pub resolution: f64,
    pub max_height_percentage: f64,
    pub ignore_bg: bool,
    #[serde(flatten)]
    pub report: EvalReport,
}

/// The whole grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    pub pose: PoseMode,
    pub grid: Vec<SweepRow>,
}

/// Evaluates every parameter set of `grid` (the same for every class, the rest of `base` as
/// given) on the selected frames, reading each frame once.
pub fn sweep(
    dataset: &Dataset,
    selection: &Selection,
    base: &Settings,
    grid: &[HdfParams],
) -> Result<(SweepReport, WalkStats), EvalError> {
    let table = gt_class_table(dataset);
    let compiled = grid
        .iter()
        .map(|&params| {
            let settings = Settings {
                default: params,
                classes: Default::default(),
                ..base.clone()
            };
            Compiled::new(settings, &table).map_err(EvalError::Settings)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut scorer = Scorer::new();
    let mut results = Vec::new();
    let mut accs = vec![ClassAccumulators::default(); grid.len()];
    let stats = for_each_gt_frame(dataset, selection, |gf| {
        for (config, acc) in compiled.iter().zip(accs.iter_mut()) {
            scorer.score_gt_boxes(gf, config, None, &mut results)?;
            for (entry, r) in gf.instances.iter().zip(&results) {
                acc.add(entry.class_name, r);
            }
        }
        Ok(())
    })?;
    if stats.instances == 0 {
        return Err(super::no_instances(dataset, selection, &stats));
    }
    let grid = grid
        .iter()
        .zip(&accs)
        .map(|(p, acc)| SweepRow {
            resolution: p.resolution,
            max_height_percentage: p.max_height_percentage,
            ignore_bg: p.ignore_bg,
            report: acc.report(),
        })
        .collect();
    Ok((
        SweepReport {
            pose: base.pose,
            grid,
        },
        stats,
    ))
}
