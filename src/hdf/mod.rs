//! The Cumulative Histogram Depth Filter (HDF) of the paper, in **paper mode**: exactly the
//! semantics of `shared/docs/hdf-reference.md` (NumPy `np.histogram` binning, peak regions grown
//! with `min_height`, stable ordering by count, `ignore_bg`, bounds `e[left]..=e[right]`).
//!
//! Owns the filter parameters (per class, with a default set), the reusable filter state (no
//! allocation per call once warm) and the decision it reports for diagnostics. Pure: it knows
//! nothing of cameras, detectors or transport.
//!
//! The filter's decision is a depth interval (or "keep every valid pixel"), so the kept mask is
//! `valid && lower <= depth <= upper` over the region of interest; [`HdfDecision::keeps`] is that
//! test, and [`HdfFilter::run_mask`] materialises it.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::image::{is_valid_depth, DepthImage, PixelBox};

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

/// Filter parameters for each class, with a default for classes not named.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassParams {
    /// Parameters for any class without its own entry.
    #[serde(default)]
    pub default: HdfParams,
    /// Per-class overrides, by class name.
    #[serde(default)]
    pub classes: BTreeMap<String, HdfParams>,
}

impl ClassParams {
    /// The same parameters for every class.
    pub fn uniform(params: HdfParams) -> Self {
        Self {
            default: params,
            classes: BTreeMap::new(),
        }
    }

    /// The parameters for `class`.
    pub fn get(&self, class: &str) -> &HdfParams {
        self.classes.get(class).unwrap_or(&self.default)
    }

    /// Validates every entry; the error names the class.
    pub fn validate(&self) -> Result<(), (String, ParamsError)> {
        self.default
            .validate()
            .map_err(|e| ("default".to_string(), e))?;
        for (name, p) in &self.classes {
            p.validate().map_err(|e| (name.clone(), e))?;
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
        self.kept_interval()
            .is_some_and(|(lo, hi)| lo <= depth_m && depth_m <= hi)
    }

    /// The kept depths as one closed interval `[lo, hi]` (validity included: `lo > 0`,
    /// `hi` finite, and NaN fails both comparisons), so that a loop over pixels tests
    /// `lo <= d && d <= hi` and nothing else; `None` when nothing is kept. Exactly
    /// [`HdfDecision::keeps`].
    #[inline]
    pub fn kept_interval(&self) -> Option<(f64, f64)> {
        // The smallest positive double: `d >= POS` is `d > 0` (NaN aside).
        const POS: f64 = f64::from_bits(1);
        match *self {
            HdfDecision::Empty => None,
            HdfDecision::KeepAll { .. } => Some((POS, f64::MAX)),
            HdfDecision::Region {
                lower_m, upper_m, ..
            } => Some((lower_m.max(POS), upper_m.min(f64::MAX))),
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

/// The region of interest the filter reads: a pixel box, optionally narrowed by a mask of the
/// box (for example an instance-segmentation mask): `bbox.area()` bytes, row-major within the
/// box, non-zero = inside. A mask of any other length is ignored (the whole box is read).
///
/// Optionally, an image-sized `exclude` mask (row-major, non-zero = left out) removes pixels
/// from the region, for example the floor ([`crate::geometry::floor::write_floor_mask`]); not
/// paper mode, and off unless set. An `exclude` mask of any other length than the image's is
/// ignored.
#[derive(Debug, Clone, Copy)]
pub struct Roi<'a> {
    pub bbox: PixelBox,
    pub mask: Option<&'a [u8]>,
    pub exclude: Option<&'a [u8]>,
}

impl<'a> Roi<'a> {
    pub fn boxed(bbox: PixelBox) -> Self {
        Self {
            bbox,
            mask: None,
            exclude: None,
        }
    }

    pub fn masked(bbox: PixelBox, mask: &'a [u8]) -> Self {
        Self {
            bbox,
            mask: Some(mask),
            exclude: None,
        }
    }

    /// The same region without the pixels that `exclude` (image-sized) marks non-zero.
    pub fn excluding(self, exclude: &'a [u8]) -> Self {
        Self {
            exclude: Some(exclude),
            ..self
        }
    }

    /// Calls `f(row)` with the depth values of each row of the box (valid or not), top to
    /// bottom. Ignores `mask` and `exclude`: for plain boxes only. A box outside the image reads
    /// nothing.
    #[inline]
    pub fn for_each_row(&self, depth: &DepthImage, mut f: impl FnMut(&[f64])) {
        let b = self.bbox;
        if !b.fits(depth.width, depth.height) || depth.depth_m.len() < depth.width * depth.height {
            return;
        }
        for v in b.y1..=b.y2 {
            let row = v * depth.width;
            f(&depth.depth_m[row + b.x1..=row + b.x2]);
        }
    }

    /// Calls `f(u, v, depth_m)` for every pixel of the region (valid or not), row-major, in
    /// full-image coordinates. A box outside the image reads nothing.
    #[inline]
    pub fn for_each(&self, depth: &DepthImage, mut f: impl FnMut(usize, usize, f64)) {
        let b = self.bbox;
        if !b.fits(depth.width, depth.height) || depth.depth_m.len() < depth.width * depth.height {
            return;
        }
        let bw = b.width();
        let mask = self.mask.filter(|m| m.len() == b.area());
        if let Some(ex) = self
            .exclude
            .filter(|e| e.len() == depth.width * depth.height)
        {
            for v in b.y1..=b.y2 {
                let row = v * depth.width;
                let values = &depth.depth_m[row + b.x1..=row + b.x2];
                let ex_row = &ex[row + b.x1..=row + b.x2];
                let start = (v - b.y1) * bw;
                let m_row = mask.map(|m| &m[start..start + bw]);
                for (i, (&d, &e)) in values.iter().zip(ex_row).enumerate() {
                    if e == 0 && m_row.is_none_or(|m| m[i] != 0) {
                        f(b.x1 + i, v, d);
                    }
                }
            }
            return;
        }
        for v in b.y1..=b.y2 {
            let row = v * depth.width;
            let values = &depth.depth_m[row + b.x1..=row + b.x2];
            match mask {
                None => {
                    for (i, &d) in values.iter().enumerate() {
                        f(b.x1 + i, v, d);
                    }
                }
                Some(m) => {
                    let start = (v - b.y1) * bw;
                    let mrow = &m[start..start + bw];
                    for (i, (&d, &mv)) in values.iter().zip(mrow).enumerate() {
                        if mv != 0 {
                            f(b.x1 + i, v, d);
                        }
                    }
                }
            }
        }
    }
}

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
    /// The valid depth values of the region, compacted by the first pass, so the histogram pass
    /// reads a dense slice with no validity tests.
    values: Vec<f64>,
}

/// Partial histograms used when the bin count is small enough for them to stay in cache.
const LANES: usize = 4;
const LANE_MAX_BINS: usize = 4096;

impl HdfFilter {
    pub fn new() -> Self {
        Self::default()
    }

    /// Runs the filter on a region of a depth image. With an invalid region (outside the image)
    /// the decision is [`HdfDecision::Empty`].
    pub fn run(&mut self, depth: &DepthImage, roi: &Roi<'_>, params: &HdfParams) -> HdfDecision {
        let plain = roi.mask.is_none() && roi.exclude.is_none();
        self.collect(roi.bbox.area(), params, |c| {
            if plain {
                roi.for_each_row(depth, |row| c.push_row(row));
            } else {
                roi.for_each(depth, |_, _, d| c.push(d));
            }
        })
    }

    /// Runs the filter on a plain slice of depth values (a crop, already cut out). Same semantics
    /// as [`HdfFilter::run`].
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
        self.decide(valid, params).unwrap_or(HdfDecision::KeepAll {
            bins,
            valid,
            min_m: lo,
            max_m: hi,
        })
    }

    /// Runs the filter and writes the kept mask into `mask_out` (image-sized, 255 = kept, 0 =
    /// not); pixels outside the region are set to 0.
    pub fn run_mask(
        &mut self,
        depth: &DepthImage,
        roi: &Roi<'_>,
        params: &HdfParams,
        mask_out: &mut Vec<u8>,
    ) -> HdfDecision {
        let decision = self.run(depth, roi, params);
        write_kept_mask(depth, roi, &decision, mask_out);
        decision
    }

    /// Fills `self.hist` with NumPy `np.histogram(V, bins)` semantics over `[lo, hi]`.
    fn histogram(&mut self, lo: f64, hi: f64, bins: usize) {
        let (lo, hi) = if lo == hi {
            (lo - 0.5, hi + 0.5)
        } else {
            (lo, hi)
        };
        // np.linspace(lo, hi, n + 1): e[i] = i * step + lo, e[n] = hi exactly.
        let step = (hi - lo) / bins as f64;
        self.edges.clear();
        self.edges.extend((0..=bins).map(|i| i as f64 * step + lo));
        self.edges[bins] = hi;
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

/// Writes the pixels of `roi` that `decision` keeps into `mask_out` (image-sized, 255 = kept,
/// 0 = not, outside the region too).
pub fn write_kept_mask(
    depth: &DepthImage,
    roi: &Roi<'_>,
    decision: &HdfDecision,
    mask_out: &mut Vec<u8>,
) {
    mask_out.clear();
    mask_out.resize(depth.width * depth.height, 0);
    let w = depth.width;
    roi.for_each(depth, |u, v, d| {
        if decision.keeps(d) {
            mask_out[v * w + u] = 255;
        }
    });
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
