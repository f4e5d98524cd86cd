//! Accuracy against ground-truth outlines: IoU ≥ 0.95 and symmetric Hausdorff ≤ 3 mm, on the
//! repository's fixtures always, and on the 14 shared YCB renderings when present.

mod common;
use common::*;

#[test]
fn fixtures_meet_the_accuracy_targets() {
    let set = fixtures();
    assert!(set.len() >= 3);
    for gt in &set {
        let out = run(&image(gt), gt.homography).unwrap_or_else(|e| panic!("{}: {e}", gt.name));
        let (iou, hd) = score(&out, &gt.outline_mm);
        println!("{}: IoU {iou:.4}, Hausdorff {hd:.2} mm", gt.name);
        assert!(
            iou >= MIN_IOU && hd <= MAX_HAUSDORFF_MM,
            "{}: IoU {iou:.4}, Hausdorff {hd:.2} mm",
            gt.name
        );
        // The C-space outline of an 8 mm fingertip lies 8 mm out (within the chord tolerance).
        let c = out.cspace_outline(8.0).unwrap();
        let d = polygon::metrics::directed_hausdorff(&c, &out.outline_mm, 0.5);
        assert!(
            (d - 8.0).abs() < 0.05,
            "{}: C-space outline {d:.3} mm from the outline",
            gt.name
        );
    }
}

/// Every one of the 14 meets the targets (the last, the bleach bottle, since its slots close,
/// polygon::refine, and its shoulder falls smoothly into a valley, polygon::flank: 0.9793 /
/// 2.95 mm; 0.9754 / 4.04 mm before, 0.931 / 7.32 mm before the shadow-valley rule,
/// polygon::shadow::join_before_valley). All are scored before the test fails.
#[test]
fn shared_ycb_renderings_meet_the_accuracy_targets() {
    let Some(set) = shared_set() else {
        eprintln!("../shared/objects not present: skipped");
        return;
    };
    assert_eq!(set.len(), 14);
    let mut failures = Vec::new();
    for gt in &set {
        let out = match run(&image(gt), gt.homography) {
            Ok(o) => o,
            Err(e) => {
                failures.push(format!("{}: {e}", gt.name));
                continue;
            }
        };
        let (iou, hd) = score(&out, &gt.outline_mm);
        println!("{}: IoU {iou:.4}, Hausdorff {hd:.2} mm", gt.name);
        if iou < MIN_IOU || hd > MAX_HAUSDORFF_MM {
            failures.push(format!(
                "{}: IoU {iou:.4} (min {MIN_IOU}), Hausdorff {hd:.2} mm (max {MAX_HAUSDORFF_MM})",
                gt.name
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
