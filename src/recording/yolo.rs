//! The Ultralytics YOLO segmentation layout: polygons from instance masks, label rows, and the
//! writer of a data set (`images/{train,val}/NAME.EXT`, `labels/{train,val}/NAME.txt`,
//! `data.yaml`).
//!
//! A label file has one row per instance: `CLASS x1 y1 x2 y2 ...`, the polygon's vertices
//! normalised by the image width and height (0..=1, six decimals). An image without instances
//! gets an empty label file (a background image).
//!
//! **Polygons.** A mask is split into its 8-connected parts; each part's outer boundary is
//! traced along the pixel edges (holes are filled: a polygon row cannot carry them) and
//! simplified with Douglas-Peucker at 1 pixel. An instance cut into several parts by an occluder
//! (a pallet behind a post) keeps **all** its parts in **one** row: the parts are joined, largest
//! first, each to the nearest vertex of what is joined so far, by a zero-width bridge (there and
//! back along the same segment), as Ultralytics' own COCO converter does (`merge_multi_segment`).
//! So one instance is one row, and the box Ultralytics derives from the row is the instance's
//! visible box. Parts under [`MIN_PART_PX`] pixels are dropped unless nothing else is left.
//!
//! `data.yaml` names no `path`: Ultralytics then takes the directory of the YAML file as the
//! root, so the data set can be moved.

use std::path::{Path, PathBuf};

use super::RecordingError;

/// Parts of a mask smaller than this (pixels) are left out of its polygon when a larger part
/// exists.
pub const MIN_PART_PX: usize = 4;

/// Douglas-Peucker tolerance, pixels.
pub const SIMPLIFY_PX: f64 = 1.0;

/// Largest image side the polygon tracer accepts (the step bound below relies on it).
pub const MAX_SIDE: usize = 16_384;

/// The polygons (pixel-corner coordinates, `0..=w` x `0..=h`) of the 8-connected parts of
/// `mask` (`w` x `h`, row-major, non-zero = inside), each a closed ring without its first vertex
/// repeated, and the pixel count of its part; largest part first. Empty when the mask is empty or
/// its size does not match.
pub fn mask_parts(mask: &[u8], w: usize, h: usize) -> Vec<(Vec<[f64; 2]>, usize)> {
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE || mask.len() != w * h {
        return Vec::new();
    }
    let mut label = vec![0u32; w * h];
    let mut parts = Vec::new();
    let mut stack = Vec::new();
    let mut next = 0u32;
    for start in 0..w * h {
        if mask[start] == 0 || label[start] != 0 {
            continue;
        }
        next += 1;
        label[start] = next;
        stack.push(start);
        let mut count = 0usize;
        while let Some(i) = stack.pop() {
            count += 1;
            let (u, v) = (i % w, i / w);
            for dv in -1i64..=1 {
                for du in -1i64..=1 {
                    let (nu, nv) = (u as i64 + du, v as i64 + dv);
                    if nu < 0 || nv < 0 || nu >= w as i64 || nv >= h as i64 {
                        continue;
                    }
                    let j = nv as usize * w + nu as usize;
                    if mask[j] != 0 && label[j] == 0 {
                        label[j] = next;
                        stack.push(j);
                    }
                }
            }
        }
        // `start` is the part's first pixel in raster order: its top edge is on the boundary.
        let ring = trace(&label, w, h, next, start);
        parts.push((ring, count));
    }
    parts.sort_by_key(|p| std::cmp::Reverse(p.1));
    parts
}

/// Follows the outer boundary of part `id` along pixel edges, starting at the top-left corner
/// of pixel `start` heading east (+u) with the part on the right (image y down). Diagonal
/// contacts count as connected, as in the labelling. Returns the corners where it turns.
fn trace(label: &[u32], w: usize, h: usize, id: u32, start: usize) -> Vec<[f64; 2]> {
    let inside = |u: i64, v: i64| {
        u >= 0 && v >= 0 && u < w as i64 && v < h as i64 && label[v as usize * w + u as usize] == id
    };
    // Directions: 0 east, 1 south, 2 west, 3 north (y down).
    const D: [(i64, i64); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
    let (su, sv) = ((start % w) as i64, (start / w) as i64);
    let (mut x, mut y, mut d) = (su, sv, 0usize);
    let mut ring = vec![[x as f64, y as f64]];
    // Each pixel edge is walked at most once per direction.
    let max_steps = 4 * (w + 1) * (h + 1);
    for _ in 0..max_steps {
        x += D[d].0;
        y += D[d].1;
        if x == su && y == sv && d == 3 {
            // Back at the start corner, arriving from the south: the ring is closed.
            break;
        }
        // The pixels ahead of corner (x, y) for heading d: ahead-left and ahead-right.
        let (al, ar) = match d {
            0 => ((x, y - 1), (x, y)),
            1 => ((x, y), (x - 1, y)),
            2 => ((x - 1, y), (x - 1, y - 1)),
            _ => ((x - 1, y - 1), (x, y - 1)),
        };
        let nd = if inside(al.0, al.1) {
            (d + 3) % 4 // turn left (also at a diagonal contact: 8-connected)
        } else if inside(ar.0, ar.1) {
            d
        } else {
            (d + 1) % 4 // turn right
        };
        if nd != d {
            ring.push([x as f64, y as f64]);
            d = nd;
        }
    }
    ring
}

/// Douglas-Peucker simplification of a closed ring with tolerance `eps` pixels; rings of three
/// vertices or fewer come back as they are.
pub fn simplify(ring: &[[f64; 2]], eps: f64) -> Vec<[f64; 2]> {
    if ring.len() <= 3 {
        return ring.to_vec();
    }
    // Split at vertex 0 and the vertex farthest from it.
    let far = (1..ring.len())
        .max_by(|&a, &b| dist2(ring[0], ring[a]).total_cmp(&dist2(ring[0], ring[b])))
        .unwrap_or(1);
    let mut keep = vec![false; ring.len()];
    keep[0] = true;
    keep[far] = true;
    let closed: Vec<[f64; 2]> = ring.iter().copied().chain([ring[0]]).collect();
    let mut stack = vec![(0usize, far), (far, ring.len())];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (mut best, mut best_d) = (a, -1.0);
        for (i, &p) in closed.iter().enumerate().take(b).skip(a + 1) {
            let d = seg_dist(p, closed[a], closed[b]);
            if d > best_d {
                best_d = d;
                best = i;
            }
        }
        if best_d > eps {
            keep[best] = true;
            stack.push((a, best));
            stack.push((best, b));
        }
    }
    let out: Vec<[f64; 2]> = ring
        .iter()
        .zip(&keep)
        .filter(|(_, &k)| k)
        .map(|(p, _)| *p)
        .collect();
    if out.len() >= 3 {
        out
    } else {
        ring.to_vec()
    }
}

fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist2(p, [a[0] + t * dx, a[1] + t * dy]).sqrt()
}

/// Joins rings into one by zero-width bridges: each ring after the first is entered from the
/// nearest vertex of what is joined so far, walked once round, and left the same way back.
pub fn merge_rings(rings: &[Vec<[f64; 2]>]) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::new();
    for ring in rings.iter().filter(|r| !r.is_empty()) {
        if out.is_empty() {
            out.extend_from_slice(ring);
            continue;
        }
        let mut best = (0usize, 0usize, f64::INFINITY);
        for (i, &p) in out.iter().enumerate() {
            for (j, &q) in ring.iter().enumerate() {
                let d = dist2(p, q);
                if d < best.2 {
                    best = (i, j, d);
                }
            }
        }
        let (i, j, _) = best;
        let mut joined = Vec::with_capacity(out.len() + ring.len() + 2);
        joined.extend_from_slice(&out[..=i]);
        joined.extend(ring[j..].iter().chain(&ring[..j]));
        joined.push(ring[j]);
        joined.extend_from_slice(&out[i..]);
        out = joined;
    }
    out
}

/// The one polygon of an instance mask (see the module doc), in pixel-corner coordinates; empty
/// when the mask is empty.
pub fn mask_polygon(mask: &[u8], w: usize, h: usize) -> Vec<[f64; 2]> {
    let parts = mask_parts(mask, w, h);
    let rings: Vec<Vec<[f64; 2]>> = parts
        .iter()
        .enumerate()
        .filter(|(k, (_, px))| *k == 0 || *px >= MIN_PART_PX)
        .map(|(_, (ring, _))| simplify(ring, SIMPLIFY_PX))
        .collect();
    merge_rings(&rings)
}

/// One label row: `class` and the polygon normalised by `w` x `h`; `None` for fewer than three
/// vertices.
pub fn label_row(class: usize, polygon: &[[f64; 2]], w: usize, h: usize) -> Option<String> {
    if polygon.len() < 3 || w == 0 || h == 0 {
        return None;
    }
    let mut row = class.to_string();
    for p in polygon {
        let x = (p[0] / w as f64).clamp(0.0, 1.0);
        let y = (p[1] / h as f64).clamp(0.0, 1.0);
        row.push_str(&format!(" {x:.6} {y:.6}"));
    }
    Some(row)
}

/// The split an image goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    Train,
    Val,
}

impl Split {
    pub fn dir(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
        }
    }
}

/// Writes a YOLO segmentation data set under `root`.
#[derive(Debug)]
pub struct YoloWriter {
    root: PathBuf,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RecordingError + '_ {
    move |error| RecordingError::Io {
        path: path.to_path_buf(),
        error,
    }
}

impl YoloWriter {
    /// Creates the directories and writes `data.yaml` naming `names` (class id = index).
    pub fn create(root: &Path, names: &[&str]) -> Result<Self, RecordingError> {
        for kind in ["images", "labels"] {
            for split in [Split::Train, Split::Val] {
                let dir = root.join(kind).join(split.dir());
                std::fs::create_dir_all(&dir).map_err(io(&dir))?;
            }
        }
        let yaml = root.join("data.yaml");
        std::fs::write(&yaml, data_yaml(names)).map_err(io(&yaml))?;
        Ok(Self {
            root: root.to_path_buf(),
        })
    }

    /// Writes image `name.ext` (already encoded) and its label rows.
    pub fn write(
        &self,
        split: Split,
        name: &str,
        ext: &str,
        image: &[u8],
        rows: &[String],
    ) -> Result<(), RecordingError> {
        let img = self
            .root
            .join("images")
            .join(split.dir())
            .join(format!("{name}.{ext}"));
        std::fs::write(&img, image).map_err(io(&img))?;
        let lbl = self
            .root
            .join("labels")
            .join(split.dir())
            .join(format!("{name}.txt"));
        let mut text = rows.join("\n");
        if !text.is_empty() {
            text.push('\n');
        }
        std::fs::write(&lbl, text).map_err(io(&lbl))?;
        Ok(())
    }
}

/// The `data.yaml` text for `names`.
pub fn data_yaml(names: &[&str]) -> String {
    let mut s = String::from(
        "# Ultralytics YOLO segmentation data set written by hdf3d (no `path`: the root is this\n\
         # file's directory).\ntrain: images/train\nval: images/val\nnames:\n",
    );
    for (i, n) in names.iter().enumerate() {
        s.push_str(&format!("  {i}: {n}\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask(rows: &[&str]) -> (Vec<u8>, usize, usize) {
        let h = rows.len();
        let w = rows[0].len();
        let m = rows
            .iter()
            .flat_map(|r| r.bytes().map(|b| u8::from(b == b'#')))
            .collect();
        (m, w, h)
    }

    /// Shoelace area of a ring.
    fn area(ring: &[[f64; 2]]) -> f64 {
        let n = ring.len();
        0.5 * (0..n)
            .map(|i| {
                let (a, b) = (ring[i], ring[(i + 1) % n]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
    }

    #[test]
    fn a_rectangle_traces_to_its_four_pixel_corners() {
        let (m, w, h) = mask(&["......", ".###..", ".###..", "......"]);
        let parts = mask_parts(&m, w, h);
        assert_eq!(parts.len(), 1);
        let (ring, px) = &parts[0];
        assert_eq!(*px, 6);
        assert_eq!(ring, &vec![[1.0, 1.0], [4.0, 1.0], [4.0, 3.0], [1.0, 3.0]]);
        // Clockwise on screen (y down) is a positive shoelace area here, equal to the pixels.
        assert_eq!(area(ring), 6.0);
    }

    #[test]
    fn an_l_shape_and_a_hole_keep_the_outer_area() {
        let (m, w, h) = mask(&["###.", "#...", "#..."]);
        let (ring, px) = &mask_parts(&m, w, h)[0];
        assert_eq!((*px, area(ring)), (5, 5.0));
        assert_eq!(ring.len(), 6);
        // A ring with a hole: the outer boundary only, the hole filled.
        let (m, w, h) = mask(&["###", "#.#", "###"]);
        let (ring, px) = &mask_parts(&m, w, h)[0];
        assert_eq!((*px, area(ring)), (8, 9.0));
    }

    #[test]
    fn diagonal_contacts_are_one_part_and_separate_blobs_two() {
        let (m, w, h) = mask(&["#..", ".#.", "..#"]);
        let parts = mask_parts(&m, w, h);
        assert_eq!(parts.len(), 1);
        assert_eq!(parts[0].1, 3);
        assert_eq!(area(&parts[0].0), 3.0);
        let (m, w, h) = mask(&["##...#", "##....", "......"]);
        let parts = mask_parts(&m, w, h);
        assert_eq!(parts.iter().map(|p| p.1).collect::<Vec<_>>(), vec![4, 1]);
    }

    #[test]
    fn touching_the_image_border_stays_inside_the_image() {
        let (m, w, h) = mask(&["####", "####"]);
        let (ring, _) = &mask_parts(&m, w, h)[0];
        assert_eq!(ring, &vec![[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]);
        let row = label_row(3, ring, w, h).unwrap();
        assert_eq!(
            row,
            "3 0.000000 0.000000 1.000000 0.000000 1.000000 1.000000 0.000000 1.000000"
        );
    }

    #[test]
    fn simplify_straightens_a_staircase_within_a_pixel() {
        // A 45-degree staircase triangle: 10 x 10 lower-left half.
        let rows: Vec<String> = (0..10)
            .map(|v| (0..10).map(|u| if u <= v { '#' } else { '.' }).collect())
            .collect();
        let refs: Vec<&str> = rows.iter().map(|s| s.as_str()).collect();
        let (m, w, h) = mask(&refs);
        let (ring, px) = &mask_parts(&m, w, h)[0];
        assert_eq!(*px, 55);
        assert!(ring.len() > 10);
        let s = simplify(ring, SIMPLIFY_PX);
        assert!(s.len() <= 5, "{s:?}");
        assert!((area(&s) - 55.0).abs() < 10.0);
        // Every original vertex within the tolerance of the simplified ring.
        for p in ring {
            let d = (0..s.len())
                .map(|i| seg_dist(*p, s[i], s[(i + 1) % s.len()]))
                .fold(f64::INFINITY, f64::min);
            assert!(d <= SIMPLIFY_PX + 1e-9);
        }
    }

    #[test]
    fn two_parts_merge_into_one_row_whose_box_is_their_union() {
        let (m, w, h) = mask(&["##....", "##..##", "....##"]);
        let poly = mask_polygon(&m, w, h);
        let xs: Vec<f64> = poly.iter().map(|p| p[0]).collect();
        let ys: Vec<f64> = poly.iter().map(|p| p[1]).collect();
        let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(
            (min(&xs), max(&xs), min(&ys), max(&ys)),
            (0.0, 6.0, 0.0, 3.0)
        );
        // The bridges add no area: the merged ring's area is the two parts'.
        assert_eq!(area(&poly), 8.0);
        // A single-pixel speck beside a big part is dropped.
        let (m, w, h) = mask(&["###...#", "###....", "###...."]);
        let poly = mask_polygon(&m, w, h);
        assert!(poly.iter().all(|p| p[0] <= 3.0));
    }

    #[test]
    fn empty_or_mismatched_masks_give_nothing() {
        assert!(mask_polygon(&[0; 12], 4, 3).is_empty());
        assert!(mask_polygon(&[1; 11], 4, 3).is_empty());
        assert!(label_row(0, &[[0.0, 0.0], [1.0, 1.0]], 4, 3).is_none());
    }

    #[test]
    fn writer_lays_out_images_labels_and_data_yaml() {
        let dir = tempfile::tempdir().unwrap();
        let names = crate::detections::LOCO_CLASSES;
        let w = YoloWriter::create(dir.path(), &names).unwrap();
        w.write(Split::Val, "a", "jpg", b"xx", &["1 0 0 1 0 1 1".into()])
            .unwrap();
        w.write(Split::Train, "b", "jpg", b"yy", &[]).unwrap();
        let yaml = std::fs::read_to_string(dir.path().join("data.yaml")).unwrap();
        assert!(yaml.contains("train: images/train\nval: images/val\nnames:\n  0: forklift\n  1: pallet\n  2: pallet_truck\n  3: small_load_carrier\n  4: stillage\n"));
        assert_eq!(
            std::fs::read_to_string(dir.path().join("labels/val/a.txt")).unwrap(),
            "1 0 0 1 0 1 1\n"
        );
        assert_eq!(
            std::fs::read_to_string(dir.path().join("labels/train/b.txt")).unwrap(),
            ""
        );
        assert_eq!(
            std::fs::read(dir.path().join("images/train/b.jpg")).unwrap(),
            b"yy"
        );
    }
}
