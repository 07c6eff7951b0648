//! The Cumulative Histogram Depth Filter (HDF) of the paper, in **paper mode**: exactly the
//! semantics of `shared/docs/hdf-reference.md` (NumPy `np.histogram` binning, peak regions grown
//! with `min_height`, stable ordering by count, `ignore_bg`, bounds `e[left]..=e[right]`).
//!
//! Owns the filter parameters, the reusable filter state (no allocation per call once warm) and
//! the decision it reports for diagnostics. Pure: it knows nothing of cameras, classes,
//! detectors or transport.
//!
//! The filter reads depth as the sensor gave it ([`crate::image::DepthPixels`]): raw 16-bit
//! depth is binned through a table over the region's raw values, never converted pixel by
//! pixel; metric depth is compacted into `f64` and binned with NumPy's rule. Both give the
//! reference's bins exactly. The decision is a depth interval (or "keep every valid pixel"), so
//! the kept mask is `valid && lower <= depth <= upper` over the region of interest;
//! [`HdfDecision::kept_range`] is that interval.

use serde::{Deserialize, Serialize};

use crate::image::{
    is_valid_depth, raw_key, DepthImage, DepthRange, DepthView, Pixel, Roi, TypedDepthView,
};

/// Most histogram bins a filter call may use (`max(depth) * resolution`). Larger requests are
/// clamped by validation of the parameters rather than allocating without bound.
pub const MAX_BINS: usize = 1 << 20;

/// The filter's three parameters (paper Section III.B).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HdfParams {
    /// Histogram bins per metre (1 = one bin per metre, 100 = one per centimetre).
    pub resolution: f64,
    /// Region-growing threshold, in percent of the highest bin (5 means 5 %).
    pub max_height_percentage: f64,
    /// Skip regions that reach the farthest bin (the background), unless every region does.
    pub ignore_bg: bool,
}

impl Default for HdfParams {
    /// The paper's best setting on simulated data (Table 2): `r = 1`, `p = 5`, `ignore_bg`.
    fn default() -> Self {
        Self {
            resolution: 1.0,
            max_height_percentage: 5.0,
            ignore_bg: true,
        }
    }
}

/// Why a set of parameters was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    #[error("resolution must be a finite number in (0, 10000] bins per metre, got {0}")]
    Resolution(f64),
    #[error("max_height_percentage must be a finite number in [0, 100], got {0}")]
    HeightPercentage(f64),
}

impl HdfParams {
    /// Checks the parameters are usable: `resolution` in `(0, 10000]`, percentage in `[0, 100]`.
    pub fn validate(&self) -> Result<(), ParamsError> {
        if !(self.resolution.is_finite() && self.resolution > 0.0 && self.resolution <= 10_000.0) {
            return Err(ParamsError::Resolution(self.resolution));
        }
        if !(self.max_height_percentage.is_finite()
            && (0.0..=100.0).contains(&self.max_height_percentage))
        {
            return Err(ParamsError::HeightPercentage(self.max_height_percentage));
        }
        Ok(())
    }
}

/// The chosen peak region, in bin indices (inclusive) and its pixel count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeakRegion {
    /// The first peak (bin index) that produced this region.
    pub peak: usize,
    pub left: usize,
    pub right: usize,
    pub count: u64,
}

/// What the filter decided for one region of interest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HdfDecision {
    /// No valid depth in the region: nothing is kept.
    Empty,
    /// No bin rose above the threshold (for example one bin, or a flat histogram): every valid
    /// pixel is kept.
    KeepAll {
        bins: usize,
        valid: usize,
        min_m: f64,
        max_m: f64,
    },
    /// A dominant region was chosen: valid pixels with `lower_m <= depth <= upper_m` are kept.
    Region {
        bins: usize,
        valid: usize,
        /// How many distinct peak regions there were.
        regions: usize,
        chosen: PeakRegion,
        lower_m: f64,
        upper_m: f64,
    },
}

impl HdfDecision {
    /// Whether a depth value (in metres) is kept by this decision.
    #[inline]
    pub fn keeps(&self, depth_m: f64) -> bool {
        self.kept_range().is_some_and(|r| r.keeps(depth_m))
    }

    /// The kept depths as one closed interval (validity aside: a pixel must also be a
    /// reading); `None` when nothing is kept.
    #[inline]
    pub fn kept_range(&self) -> Option<DepthRange> {
        match *self {
            HdfDecision::Empty => None,
            HdfDecision::KeepAll { .. } => Some(DepthRange::ALL),
            HdfDecision::Region {
                lower_m, upper_m, ..
            } => Some(DepthRange {
                lo_m: lower_m,
                hi_m: upper_m,
            }),
        }
    }

    /// Histogram bin count used (0 when there was no valid depth).
    pub fn bins(&self) -> usize {
        match *self {
            HdfDecision::Empty => 0,
            HdfDecision::KeepAll { bins, .. } | HdfDecision::Region { bins, .. } => bins,
        }
    }

    /// Number of valid pixels in the region of interest.
    pub fn valid(&self) -> usize {
        match *self {
            HdfDecision::Empty => 0,
            HdfDecision::KeepAll { valid, .. } | HdfDecision::Region { valid, .. } => valid,
        }
    }
}

/// [`HdfFilter::framing`] passes over a region that frames its box but holds less than this
/// share of the filter's own choice's pixels: a slice of the object, a flying pixel's band or a
/// background sliver, not the object an occluder hid (ours; a region that small is seldom
/// the object, and a stack's top box read from it turns every box below it).
pub const FRAMING_MIN_SHARE: f64 = 0.25;

/// Reusable filter state: the histogram, its edges and the candidate regions. Create one per
/// worker and call [`HdfFilter::run`] for every box; after the first calls it does not allocate.
#[derive(Debug, Default, Clone)]
pub struct HdfFilter {
    hist: Vec<u64>,
    edges: Vec<f64>,
    regions: Vec<PeakRegion>,
    /// `LANES` interleaved partial histograms (`lane * bins + bin`), so that runs of equal bins
    /// do not serialise on one counter; summed into `hist`.
    lanes: Vec<u32>,
    /// Metric depth: the valid values of the region, compacted by the first pass, so the
    /// histogram pass reads a dense slice with no validity tests.
    values: Vec<f64>,
    /// Raw 16-bit depth: the key of each bin's first raw value (bins 1..), and with many bins
    /// the bin of every key from the region's smallest to its largest.
    starts: Vec<i32>,
    bin_of_raw: Vec<u32>,
    /// Raw 16-bit depth: the region's keys, gathered (masked out = no reading).
    keys: Vec<i16>,
    /// `f32` metres: the region's keys (bits of the readings; 0 = no reading), gathered.
    keys32: Vec<u32>,
}

/// Partial histograms used when the bin count is small enough for them to stay in cache.
const LANES: usize = 4;
const LANE_MAX_BINS: usize = 4096;
/// Up to this many bins, raw depth is binned by packed counts against each bin's first value.
const FEW_BINS: usize = 24;
/// Pixels counted in 16 bits at a time (so that counts vectorise with the 16-bit keys).
const CHUNK: usize = 1 << 15;

impl HdfFilter {
    pub fn new() -> Self {
        Self::default()
    }

    /// Runs the filter on a region of a depth image. A region that cannot be read (outside the
    /// image, a mask of the wrong length: see [`Roi::check`]) reads nothing: the decision is
    /// [`HdfDecision::Empty`].
    pub fn run(&mut self, depth: &DepthImage, roi: &Roi<'_>, params: &HdfParams) -> HdfDecision {
        if roi.check(depth.width, depth.height).is_err() {
            return HdfDecision::Empty;
        }
        match depth.view() {
            TypedDepthView::Raw16(view) => self.run_raw16(&view, roi, params),
            TypedDepthView::Metres32(view) => self.run_metres32(&view, roi, params),
        }
    }

    /// The filter on `f32` metres. Their keys (the bits of a positive finite value) order as
    /// the values do, so with few bins each bin is a run of keys and is counted with packed
    /// compares against its first key, as for raw depth; with many, the values are compacted
    /// into `f64` and binned with NumPy's rule.
    fn run_metres32(
        &mut self,
        view: &DepthView<'_, f32>,
        roi: &Roi<'_>,
        params: &HdfParams,
    ) -> HdfDecision {
        let mut keys = std::mem::take(&mut self.keys32);
        keys.clear();
        roi.for_each_row(view, |_, row, mask| match mask {
            None => keys.extend(row.iter().map(|&d| d.key())),
            Some(m) => keys.extend(
                row.iter()
                    .zip(m)
                    .map(|(&d, &mv)| if mv != 0 { d.key() } else { 0 }),
            ),
        });
        let decision = self.decide_keys32(&keys, params);
        self.keys32 = keys;
        decision
    }

    fn decide_keys32(&mut self, keys: &[u32], params: &HdfParams) -> HdfDecision {
        let lo = keys
            .iter()
            .map(|&k| if k == 0 { u32::MAX } else { k })
            .min()
            .unwrap_or(u32::MAX);
        let hi = keys.iter().copied().max().unwrap_or(0);
        let valid = keys.iter().filter(|&&k| k != 0).count();
        if valid == 0 {
            return HdfDecision::Empty;
        }
        let metres = |k: u32| <f32 as Pixel>::metres(k, 1.0);
        let (lo_m, hi_m) = (metres(lo), metres(hi));
        let bins = bin_count(hi_m, params.resolution);
        if bins > FEW_BINS {
            return self.collect(keys.len(), params, |c| {
                for &k in keys {
                    c.push(if k == 0 { 0.0 } else { metres(k) });
                }
            });
        }
        self.set_edges(lo_m, hi_m, bins);
        let mut at_or_above = [0u64; FEW_BINS];
        let mut prev = lo;
        for (i, count) in (1..bins).zip(at_or_above.iter_mut()) {
            // The first key of bin i; none: the bin lies past every value, and so do the rest.
            let Some(t) = <f32 as Pixel>::key_at_least(self.edges[i], 1.0) else {
                break;
            };
            let t = t.max(prev);
            prev = t;
            *count = keys.iter().filter(|&&k| k >= t).count() as u64;
        }
        self.hist_from_counts(&at_or_above, valid, bins);
        self.decide_or_keep_all(valid, params, lo_m, hi_m)
    }

    /// Runs the filter on a plain slice of depth values in metres (a crop, already cut out).
    /// Same semantics as [`HdfFilter::run`].
    pub fn run_values(&mut self, values_m: &[f64], params: &HdfParams) -> HdfDecision {
        self.collect(values_m.len(), params, |c| c.push_row(values_m))
    }

    /// Pass 1 over at most `capacity` values fed by `feed`: the valid ones compacted into
    /// `self.values`, and their range. Then the histogram and the decision.
    fn collect(
        &mut self,
        capacity: usize,
        params: &HdfParams,
        feed: impl FnOnce(&mut Compactor<'_>),
    ) -> HdfDecision {
        self.values.clear();
        self.values.resize(capacity + 1, 0.0);
        let mut c = Compactor {
            buf: &mut self.values[..],
            valid: 0,
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
        };
        feed(&mut c);
        let Compactor { valid, lo, hi, .. } = c;
        self.values.truncate(valid);
        if valid == 0 {
            return HdfDecision::Empty;
        }
        let bins = bin_count(hi, params.resolution);
        self.histogram(lo, hi, bins);
        self.decide_or_keep_all(valid, params, lo, hi)
    }

    /// Fills `self.hist` (`bins` bins) from `at_or_above[i]`, the readings at or above bin
    /// `i + 1`'s first key, and `valid`, all the readings: bin `i` holds the difference.
    fn hist_from_counts(&mut self, at_or_above: &[u64], valid: usize, bins: usize) {
        self.hist.clear();
        self.hist.resize(bins, 0);
        let mut above = valid as u64;
        for (i, h) in self.hist.iter_mut().enumerate() {
            let next = if i + 1 < bins { at_or_above[i] } else { 0 };
            *h = above - next;
            above = next;
        }
    }

    /// The decision on the filled histogram; with no peak, every valid pixel (in `[lo_m,
    /// hi_m]`) is kept.
    fn decide_or_keep_all(
        &mut self,
        valid: usize,
        params: &HdfParams,
        lo_m: f64,
        hi_m: f64,
    ) -> HdfDecision {
        self.decide(valid, params).unwrap_or(HdfDecision::KeepAll {
            bins: self.hist.len(),
            valid,
            min_m: lo_m,
            max_m: hi_m,
        })
    }

    /// The filter on raw 16-bit depth, without converting a pixel. Pass 1 finds the smallest
    /// and largest raw value. The metres of a raw value are `raw * scale / 1000`, as in the
    /// reference, and monotone in it, so each bin is a run of raw values: from the first whose
    /// metres reach its left edge to the one before the first reaching the next edge. Pass 2
    /// counts the pixels of each bin: for a few bins, by counting the pixels at or above each
    /// edge's first raw value (packed compares, no scatter); for many, through a table of the
    /// bin of every raw value in the region's range.
    fn run_raw16(
        &mut self,
        view: &DepthView<'_, u16>,
        roi: &Roi<'_>,
        params: &HdfParams,
    ) -> HdfDecision {
        // Pass 1: the region's keys (raw with the top bit flipped: no reading is i16::MIN;
        // masked-out pixels count as no reading) gathered into one contiguous buffer, then
        // their range and count in three packed loops over it.
        let keys = &mut self.keys;
        keys.clear();
        roi.for_each_row(view, |_, row, mask| match mask {
            None => keys.extend(row.iter().map(|&r| raw_key(r))),
            Some(m) => {
                keys.extend(
                    row.iter()
                        .zip(m)
                        .map(|(&r, &mv)| if mv != 0 { raw_key(r) } else { i16::MIN }),
                )
            }
        });
        let lo = valid_min(keys);
        let hi = keys.iter().copied().max().unwrap_or(i16::MIN);
        let valid = count_at_or_above(keys, i16::MIN + 1);
        if valid == 0 {
            return HdfDecision::Empty;
        }
        let scale = view.scale;
        let (lo_m, hi_m) = (view.metres(lo), view.metres(hi));
        let bins = bin_count(hi_m, params.resolution);
        self.set_edges(lo_m, hi_m, bins);
        // starts[i]: the key of the first raw value of bin i (i >= 1), clamped to the range
        // (a bin past the largest value starts after it: `hi + 1`, which is empty).
        self.starts.clear();
        let end = i32::from(hi) + 1;
        let mut prev = i32::from(lo);
        for i in 1..bins {
            let t = <u16 as Pixel>::key_at_least(self.edges[i], scale)
                .map_or(end, |k| i32::from(k).clamp(i32::from(lo), end))
                .max(prev);
            self.starts.push(t);
            prev = t;
        }
        self.hist.clear();
        self.hist.resize(bins, 0);
        if bins <= FEW_BINS {
            // at_or_above[i]: pixels with a key >= starts[i]; bin i holds the difference.
            let mut at_or_above = [0u64; FEW_BINS];
            for (count, &t) in at_or_above.iter_mut().zip(&self.starts) {
                // `t` lies in lo..=hi + 1; above i16::MAX nothing counts.
                if let Ok(t) = i16::try_from(t) {
                    *count = count_at_or_above(&self.keys, t) as u64;
                }
            }
            self.hist_from_counts(&at_or_above, valid, bins);
        } else {
            self.histogram_by_table(lo, hi, bins);
        }
        self.decide_or_keep_all(valid, params, lo_m, hi_m)
    }

    /// Pass 2 for many bins: the bin of every key in `lo..=hi` tabled from `self.starts`, and
    /// every gathered key counted into its bin (no reading into a spare counter).
    fn histogram_by_table(&mut self, lo: i16, hi: i16, bins: usize) {
        let len = (i32::from(hi) - i32::from(lo) + 1) as usize;
        self.bin_of_raw.clear();
        self.bin_of_raw.resize(len, 0);
        let mut start = 0usize;
        for (i, &t) in self.starts.iter().enumerate() {
            let t = ((t - i32::from(lo)) as usize).clamp(start, len);
            self.bin_of_raw[start..t].fill(i as u32);
            start = t;
        }
        self.bin_of_raw[start..].fill((bins - 1) as u32);
        let spare = bins;
        let stride = bins + 1;
        let lanes = if bins <= LANE_MAX_BINS { LANES } else { 1 };
        self.lanes.clear();
        self.lanes.resize(lanes * stride, 0);
        let table = &self.bin_of_raw[..];
        let counts = &mut self.lanes[..];
        // Keys below `lo` (no reading) wrap to at least `len`: the spare counter.
        let bin = |k: i16| -> usize {
            table
                .get(k.wrapping_sub(lo) as u16 as usize)
                .map_or(spare, |&b| b as usize)
        };
        if lanes == LANES {
            let mut chunks = self.keys.chunks_exact(LANES);
            for c in &mut chunks {
                for (lane, &k) in c.iter().enumerate() {
                    counts[lane * stride + bin(k)] += 1;
                }
            }
            for &k in chunks.remainder() {
                counts[bin(k)] += 1;
            }
        } else {
            for &k in &self.keys {
                counts[bin(k)] += 1;
            }
        }
        for (i, h) in self.hist.iter_mut().enumerate() {
            *h = (0..lanes)
                .map(|l| u64::from(self.lanes[l * stride + i]))
                .sum();
        }
    }

    /// NumPy's edges for `bins` bins over `[lo, hi]` (widened by half a metre each side when
    /// `lo == hi`): `np.linspace`, `e[i] = i * step + lo`, `e[n] = hi` exactly. Returns the
    /// range used.
    fn set_edges(&mut self, lo: f64, hi: f64, bins: usize) -> (f64, f64) {
        let (lo, hi) = if lo == hi {
            (lo - 0.5, hi + 0.5)
        } else {
            (lo, hi)
        };
        let step = (hi - lo) / bins as f64;
        self.edges.clear();
        self.edges.extend((0..=bins).map(|i| i as f64 * step + lo));
        self.edges[bins] = hi;
        (lo, hi)
    }

    /// Fills `self.hist` with NumPy `np.histogram(V, bins)` semantics over `[lo, hi]`.
    fn histogram(&mut self, lo: f64, hi: f64, bins: usize) {
        let (lo, hi) = self.set_edges(lo, hi, bins);
        self.hist.clear();
        self.hist.resize(bins, 0);
        let edges = &self.edges[..];
        let last = bins - 1;
        // NumPy's estimate of the bin, then corrected against the exact edges, so the estimate's
        // rounding never matters: bin i holds e[i] <= d < e[i+1], the last bin also d == e[n].
        let scale = bins as f64 / (hi - lo);
        let bin_of = |d: f64| -> usize {
            let f = (d - lo) * scale;
            let mut i = if f >= last as f64 { last } else { f as usize };
            while i > 0 && d < edges[i] {
                i -= 1;
            }
            while i < last && d >= edges[i + 1] {
                i += 1;
            }
            i
        };
        // Fast path: the estimate `f` is within `eps` bins of the exact position of every edge
        // (rounding errors of a few ulps in `f` and in the edges, bounded below), so when its
        // fraction is farther than `eps` from an integer, `floor(f)` is the bin, with no look
        // at the edges. Values near an edge, and `d == hi`, take the exact path.
        let span = hi - lo;
        let eps = 4.0 * f64::EPSILON * bins as f64 * (12.0 + 2.0 * lo.abs().max(hi.abs()) / span);
        let fast = eps < 0.25;
        let bin_of = |d: f64| -> usize {
            if fast {
                let f = (d - lo) * scale;
                let i = f as i64;
                let frac = f - i as f64;
                if frac > eps && frac < 1.0 - eps && i >= 0 && (i as usize) <= last {
                    return i as usize;
                }
            }
            bin_of(d)
        };
        let values = &self.values[..];
        if bins <= LANE_MAX_BINS {
            self.lanes.clear();
            self.lanes.resize(LANES * bins, 0);
            let lanes = &mut self.lanes[..];
            let mut chunks = values.chunks_exact(LANES);
            for chunk in &mut chunks {
                for (lane, &d) in chunk.iter().enumerate() {
                    lanes[lane * bins + bin_of(d)] += 1;
                }
            }
            for &d in chunks.remainder() {
                lanes[bin_of(d)] += 1;
            }
            for (i, h) in self.hist.iter_mut().enumerate() {
                *h = (0..LANES)
                    .map(|l| u64::from(self.lanes[l * bins + i]))
                    .sum();
            }
        } else {
            for &d in values {
                self.hist[bin_of(d)] += 1;
            }
        }
    }

    /// The last [`HdfFilter::run`]'s decision within depth limits (the depth gate, ours; not
    /// the paper's). A chosen region that lies within `limits` is kept as it is: the box keeps
    /// exactly what paper mode keeps. Otherwise, of that run's regions, the one with the most
    /// pixels within the limits (each bin's count times the share of it inside them; on ties
    /// the first in the run's order) is chosen and its bounds clipped to them. `ignore_bg`
    /// passes over the regions reaching the farthest bin as in paper mode (they are chosen only
    /// when no other has pixels within the limits), unless that bin lies past the limits (the
    /// background is cut off by them). `decision` is returned unchanged when it
    /// is not a region (nothing kept, or no peak), is not the last run's, or when no region has
    /// pixels within the limits.
    pub fn limit(
        &self,
        decision: HdfDecision,
        limits: DepthRange,
        params: &HdfParams,
    ) -> HdfDecision {
        let Some((bins, valid, regions, lower_m, upper_m)) = self.own_region(decision) else {
            return decision;
        };
        let (lo, hi) = (limits.lo_m, limits.hi_m);
        let edges = &self.edges;
        if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
            return decision;
        }
        if lo <= lower_m && upper_m <= hi {
            return decision;
        }
        let skip_far = params.ignore_bg && edges[bins - 1] < hi;
        let within = |r: &PeakRegion| self.within(r, lo, hi);
        let pick = |skip: bool| {
            let mut best: Option<(f64, PeakRegion)> = None;
            for r in self
                .regions
                .iter()
                .filter(|r| !(skip && r.right == bins - 1))
            {
                let n = within(r);
                if n > 0.0 && best.is_none_or(|(m, _)| n > m) {
                    best = Some((n, *r));
                }
            }
            best
        };
        // As in paper mode, the regions reaching the farthest bin are the last resort.
        let best = if skip_far {
            pick(true).or_else(|| pick(false))
        } else {
            pick(false)
        };
        let Some((_, chosen)) = best else {
            return decision;
        };
        let (lower_m, upper_m) = (edges[chosen.left].max(lo), edges[chosen.right].min(hi));
        if lower_m.partial_cmp(&upper_m) != Some(std::cmp::Ordering::Less) {
            return decision;
        }
        HdfDecision::Region {
            bins,
            valid,
            regions,
            chosen,
            lower_m,
            upper_m,
        }
    }

    /// `decision`'s bins, valid pixels, regions and bounds when it is a region of the last run.
    fn own_region(&self, decision: HdfDecision) -> Option<(usize, usize, usize, f64, f64)> {
        match decision {
            HdfDecision::Region {
                bins,
                valid,
                regions,
                lower_m,
                upper_m,
                ..
            } if bins == self.hist.len() && self.edges.len() == bins + 1 => {
                Some((bins, valid, regions, lower_m, upper_m))
            }
            _ => None,
        }
    }

    /// How many of region `r`'s pixels lie within `lo..hi`: each bin's count times the share
    /// of it inside (edges of the last run).
    fn within(&self, r: &PeakRegion, lo: f64, hi: f64) -> f64 {
        let edges = &self.edges;
        (r.left..=r.right)
            .map(
                |i| match (edges.get(i), edges.get(i + 1), self.hist.get(i)) {
                    (Some(&a), Some(&b), Some(&n)) if b > a => {
                        n as f64 * (b.min(hi) - a.max(lo)).max(0.0) / (b - a)
                    }
                    _ => 0.0,
                },
            )
            .sum()
    }

    /// The last [`HdfFilter::run`]'s decision, made to be a region that reaches every side of
    /// its box (ours; not the paper's; the perception core's `frame_check`). A detector draws
    /// a box around its object's visible pixels, so the object's depths are found along all
    /// four sides of the box. An occluder in front, or what is seen past a thin object, may
    /// hold more pixels and still miss a side. `frames(range)` says whether the depths in
    /// `range` reach every side.
    ///
    /// A chosen region that frames its box is kept as it is. Otherwise, of the regions that do
    /// (each clipped to `limits`, the depth gate's, when it is on) and hold at least
    /// [`FRAMING_MIN_SHARE`] of the chosen one's pixels within its range, the one with the most
    /// pixels within the limits is chosen (on ties the first in the run's order). `ignore_bg`
    /// passes over the regions reaching the farthest bin, as [`HdfFilter::limit`] does: they
    /// are chosen only when no other region frames the box.
    /// `decision` is returned unchanged when it is not a region, is not the last run's, or
    /// when no other region frames the box.
    pub fn framing(
        &self,
        decision: HdfDecision,
        limits: Option<DepthRange>,
        params: &HdfParams,
        frames: impl Fn(DepthRange) -> bool,
    ) -> HdfDecision {
        let Some((bins, valid, regions, lower_m, upper_m)) = self.own_region(decision) else {
            return decision;
        };
        let edges = &self.edges;
        if frames(DepthRange {
            lo_m: lower_m,
            hi_m: upper_m,
        }) {
            return decision;
        }
        let (lo, hi) = limits.map_or((f64::NEG_INFINITY, f64::INFINITY), |l| (l.lo_m, l.hi_m));
        let least = match decision {
            HdfDecision::Region { chosen, .. } => {
                FRAMING_MIN_SHARE * self.within(&chosen, lower_m, upper_m)
            }
            _ => 0.0,
        };
        let skip_far = params.ignore_bg && edges[bins - 1] < hi;
        // One pass: the best region that frames the box among those not reaching the farthest
        // bin, and among those that do. As in paper mode and `limit`, the latter are the last
        // resort: an object seen against nothing farther (a mesh stillage before a wall at its
        // own depth) reaches that bin.
        let mut best: [Option<(f64, PeakRegion, DepthRange)>; 2] = [None, None];
        for r in &self.regions {
            let range = DepthRange {
                lo_m: edges[r.left].max(lo),
                hi_m: edges[r.right].min(hi),
            };
            let n = self.within(r, lo, hi);
            let far = usize::from(skip_far && r.right == bins - 1);
            if best[far].is_some_and(|(m, ..)| n <= m)
                || range.lo_m.partial_cmp(&range.hi_m) != Some(std::cmp::Ordering::Less)
                || n <= 0.0
                || n < least
                || !frames(range)
            {
                continue;
            }
            best[far] = Some((n, *r, range));
        }
        let best = best[0].or(best[1]);
        let Some((_, chosen, range)) = best else {
            return decision;
        };
        HdfDecision::Region {
            bins,
            valid,
            regions,
            chosen,
            lower_m: range.lo_m,
            upper_m: range.hi_m,
        }
    }

    /// Steps 4-9 of the reference on the filled histogram. `None` means no peak: keep all.
    fn decide(&mut self, valid: usize, params: &HdfParams) -> Option<HdfDecision> {
        let hist = &self.hist;
        let n = hist.len();
        // argmax, first index on ties.
        let mut top = 0;
        for (i, &h) in hist.iter().enumerate() {
            if h > hist[top] {
                top = i;
            }
        }
        let min_height = hist[top] as f64 * params.max_height_percentage / 100.0;
        let mean = valid as f64 / n as f64;
        let threshold = mean.max(min_height);

        // Every peak lies in a maximal run of bins above `min_height` (a peak is above
        // `threshold >= min_height`). The region grown from any peak of a run is the same: from
        // the bin before the run (or 0) to the bin after it (or n - 1). So one pass over the runs
        // gives the distinct regions in ascending peak order.
        self.regions.clear();
        let mut k = 0;
        while k < n {
            if hist[k] as f64 <= min_height {
                k += 1;
                continue;
            }
            let start = k;
            let mut first_peak = None;
            while k < n && hist[k] as f64 > min_height {
                if first_peak.is_none() && hist[k] as f64 > threshold {
                    first_peak = Some(k);
                }
                k += 1;
            }
            let end = k - 1;
            if let Some(peak) = first_peak {
                let left = start.saturating_sub(1);
                let right = if end < n - 1 { end + 1 } else { n - 1 };
                let count = hist[left..=right].iter().sum();
                self.regions.push(PeakRegion {
                    peak,
                    left,
                    right,
                    count,
                });
            }
        }
        if self.regions.is_empty() {
            return None;
        }
        // Stable: equal counts keep ascending peak order.
        self.regions.sort_by_key(|r| std::cmp::Reverse(r.count));
        let chosen = if params.ignore_bg {
            *self
                .regions
                .iter()
                .find(|r| r.right != n - 1)
                .unwrap_or(&self.regions[0])
        } else {
            self.regions[0]
        };
        Some(HdfDecision::Region {
            bins: n,
            valid,
            regions: self.regions.len(),
            chosen,
            lower_m: self.edges[chosen.left],
            upper_m: self.edges[chosen.right],
        })
    }
}

/// The smallest key of a reading in `keys` (`i16::MAX` when there is none): packed min.
#[inline]
fn valid_min(keys: &[i16]) -> i16 {
    keys.iter()
        .map(|&k| if k == i16::MIN { i16::MAX } else { k })
        .min()
        .unwrap_or(i16::MAX)
}

/// How many of `keys` are `>= t`: packed compares, counted 16 bits at a time.
#[inline]
fn count_at_or_above(keys: &[i16], t: i16) -> usize {
    keys.chunks(CHUNK)
        .map(|c| usize::from(c.iter().map(|&k| u16::from(k >= t)).sum::<u16>()))
        .sum()
}

/// Pass 1's state: valid values compacted into `buf`, and their range.
struct Compactor<'a> {
    buf: &'a mut [f64],
    valid: usize,
    lo: f64,
    hi: f64,
}

impl Compactor<'_> {
    /// Branch-free: every value is written, and the write position advances only for valid
    /// ones (`buf` has one spare slot for the last write). Invalid values count as +inf / -inf
    /// for the range, so the plain comparisons (no NaN reaches them) compile to min / max.
    #[inline]
    fn push(&mut self, d: f64) {
        let (ok, lo, hi) = Self::classify(d);
        self.buf[self.valid] = d;
        self.valid += usize::from(ok);
        if lo < self.lo {
            self.lo = lo;
        }
        if hi > self.hi {
            self.hi = hi;
        }
    }

    /// Whether `d` is valid, and what it contributes to the minimum and the maximum.
    #[inline]
    fn classify(d: f64) -> (bool, f64, f64) {
        if is_valid_depth(d) {
            (true, d, d)
        } else {
            (false, f64::INFINITY, f64::NEG_INFINITY)
        }
    }

    /// [`Compactor::push`] for a whole row, with the range kept in four independent
    /// accumulators so that consecutive values do not wait on one min / max chain.
    #[inline]
    fn push_row(&mut self, row: &[f64]) {
        let mut lo = [self.lo; 4];
        let mut hi = [self.hi; 4];
        let mut chunks = row.chunks_exact(4);
        for chunk in &mut chunks {
            for (l, &d) in chunk.iter().enumerate() {
                let (ok, dl, dh) = Self::classify(d);
                self.buf[self.valid] = d;
                self.valid += usize::from(ok);
                if dl < lo[l] {
                    lo[l] = dl;
                }
                if dh > hi[l] {
                    hi[l] = dh;
                }
            }
        }
        for &d in chunks.remainder() {
            self.push(d);
        }
        for (l, h) in lo.into_iter().zip(hi) {
            self.lo = self.lo.min(l);
            self.hi = self.hi.max(h);
        }
    }
}

/// `n = max(1, round_half_to_even(max(V) * r))`, capped at [`MAX_BINS`].
pub fn bin_count(max_m: f64, resolution: f64) -> usize {
    let n = (max_m * resolution).round_ties_even();
    if n.is_finite() && n >= 1.0 {
        (n as usize).min(MAX_BINS)
    } else {
        1
    }
}

#[cfg(test)]
mod tests;
