//! Warping in scale space (`graphs/flow_warp_multiscale.ron`, beyond the paper: its Sec. 7)
//! on an object with two superimposed scales, a large bump carrying a grid of small ones,
//! against single-scale warping with a bias toward large scales. Features are measured in
//! f64 on bands made by an exact Gaussian (tests/support/reference.rs), not by the node
//! under test. The figures are those docs/ALGORITHM-NOTES.md quotes.

use warpgraph_runtime::ImageData;
use warpgraph_tests::{reference, run_node_outputs, run_shipped};

const W: u32 = 256;
const H: u32 = 192;
const BIG_CENTRE: (f64, f64) = (128.0, 96.0);

fn small_centres() -> Vec<(f64, f64)> {
    let mut c = Vec::new();
    for cy in (24..H - 16).step_by(24) {
        for cx in (24..W - 16).step_by(24) {
            c.push((cx as f64, cy as f64));
        }
    }
    c
}

/// A large Gaussian bump (sigma 34 px) carrying small ones (sigma 2.5 px, 24 px apart).
fn two_scales() -> ImageData {
    let centres = small_centres();
    ImageData::from_fn(W, H, 4, |x, y| {
        let (x, y) = (x as f64, y as f64);
        let g = |cx: f64, cy: f64, s: f64| {
            (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * s * s)).exp()
        };
        let small: f64 = centres.iter().map(|&(cx, cy)| 0.12 * g(cx, cy, 2.5)).sum();
        let v = (0.15 + 0.55 * g(BIG_CENTRE.0, BIG_CENTRE.1, 34.0) + small) as f32;
        [v, v, v, 1.0]
    })
}

/// What the measures say of an image's two scales.
#[derive(Debug)]
struct Features {
    /// The large bump's radius: the second moment about its centre of the low band (an
    /// exact Gaussian of sigma 4) above the border's level, per axis.
    big_radius: f64,
    /// The small bumps' mean width: the geometric mean of the principal second moments of
    /// the positive high band (image - low) within 8 px of each bump's centre.
    small_width: f64,
    /// Their median elongation: the ratio of the principal second moments' square roots
    /// (infinite for a bump smeared into a line).
    elongation: f64,
    /// How far their centroids moved, on average, pixels.
    shift: f64,
    /// Bumps left with no positive detail within 8 px of where they were: not counted in
    /// the three means above.
    lost: usize,
    /// The correlation of the high band with the input's: how much of the detail is still
    /// where it was.
    detail_kept: f64,
}

fn high_band(image: &ImageData) -> Vec<f64> {
    let grey = image.with_channels(1);
    let low = reference::gaussian_blur(&grey, 4.0);
    grey.pixels
        .iter()
        .zip(&low.pixels)
        .map(|(v, l)| (*v - *l) as f64)
        .collect()
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        ab += (x - ma) * (y - mb);
        aa += (x - ma) * (x - ma);
        bb += (y - mb) * (y - mb);
    }
    ab / (aa * bb).sqrt()
}

fn features(image: &ImageData) -> Features {
    let detail_kept = correlation(&high_band(image), &high_band(&two_scales()));
    let grey = image.with_channels(1);
    let low = reference::gaussian_blur(&grey, 4.0);
    let at = |img: &ImageData, x: u32, y: u32| img.get(x, y)[0] as f64;
    let border = (0..W).map(|x| at(&low, x, 0)).fold(f64::MAX, f64::min);
    let (mut mass, mut moment) = (0.0, 0.0);
    for y in 0..H {
        for x in 0..W {
            let v = (at(&low, x, y) - border).max(0.0);
            let r2 = (x as f64 - BIG_CENTRE.0).powi(2) + (y as f64 - BIG_CENTRE.1).powi(2);
            mass += v;
            moment += v * r2;
        }
    }
    let big_radius = (moment / mass / 2.0).sqrt();
    let centres = small_centres();
    let (mut width, mut elongations, mut shift, mut lost) = (0.0, Vec::new(), 0.0, 0);
    for &(cx, cy) in &centres {
        let (mut m, mut mx, mut my) = (0.0, 0.0, 0.0);
        let mut pixels = Vec::new();
        for y in (cy as u32 - 8)..=(cy as u32 + 8) {
            for x in (cx as u32 - 8)..=(cx as u32 + 8) {
                let (fx, fy) = (x as f64, y as f64);
                if (fx - cx).hypot(fy - cy) >= 8.0 {
                    continue;
                }
                let v = (at(&grey, x, y) - at(&low, x, y)).max(0.0);
                m += v;
                mx += v * fx;
                my += v * fy;
                pixels.push((fx, fy, v));
            }
        }
        if m < 1e-6 {
            lost += 1;
            continue;
        }
        let (mx, my) = (mx / m, my / m);
        let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
        for (fx, fy, v) in pixels {
            xx += v * (fx - mx).powi(2);
            xy += v * (fx - mx) * (fy - my);
            yy += v * (fy - my).powi(2);
        }
        let (xx, xy, yy) = (xx / m, xy / m, yy / m);
        let root = ((xx - yy).powi(2) + 4.0 * xy * xy).sqrt();
        let (major, minor) = (0.5 * (xx + yy + root), 0.5 * (xx + yy - root));
        width += (major * minor).powf(0.25);
        elongations.push((major / minor).sqrt());
        shift += (mx - cx).hypot(my - cy);
    }
    let n = (centres.len() - lost) as f64;
    Features {
        big_radius,
        small_width: width / n,
        elongation: {
            elongations.sort_by(f64::total_cmp);
            elongations[elongations.len() / 2]
        },
        shift: shift / n,
        lost,
        detail_kept,
    }
}

fn change(after: f64, before: f64) -> f64 {
    100.0 * (after / before - 1.0)
}

#[test]
fn band_split_bands_add_up_to_the_image_and_the_low_band_is_a_gaussian() {
    let image = two_scales();
    let bands = run_node_outputs(
        "band_split",
        "\"sigma\": 8.0",
        &[("image", image.clone())],
        &["low", "high"],
    );
    let (low, high) = (&bands[0], &bands[1]);
    let mut sum_error = 0.0f32;
    for y in 0..H {
        for x in 0..W {
            for c in 0..3 {
                let total = low.get(x, y)[c] + high.get(x, y)[c];
                sum_error = sum_error.max((total - image.get(x, y)[c]).abs());
            }
            assert_eq!(high.get(x, y)[3], 0.0, "the high band carries no alpha");
        }
    }
    assert!(
        sum_error < 1e-6,
        "low + high is off the image by {sum_error}"
    );
    // The low band is the scale-space pyramid's Gaussian: against an exact one, within the
    // pyramid's accuracy (0.55 % of the range measured here, away from the borders).
    let exact = reference::gaussian_blur(&image, 8.0);
    let mut worst = 0.0f32;
    for y in 24..H - 24 {
        for x in 24..W - 24 {
            worst = worst.max((low.get(x, y)[0] - exact.get(x, y)[0]).abs());
        }
    }
    eprintln!(
        "low band against an exact Gaussian: {:.5} of the range",
        worst / 0.67
    );
    assert!(worst / 0.67 < 0.006, "{}", worst / 0.67);
}

#[test]
fn multiscale_warping_sharpens_both_scales_where_a_large_scale_bias_distorts_the_small() {
    let input = features(&two_scales());
    let multi = features(&run_shipped(
        "flow_warp_multiscale.ron",
        two_scales(),
        &[],
        "recombine.output",
    ));
    let biased = features(&run_shipped(
        "flow_warp.ron",
        two_scales(),
        &[("gamma", "1.5"), ("s_max", "16")],
        "compose.output",
    ));
    let default = features(&run_shipped(
        "flow_warp.ron",
        two_scales(),
        &[],
        "compose.output",
    ));
    for (what, f) in [
        ("input", &input),
        ("multi-scale", &multi),
        ("single scale, gamma 1.5, s_max 16", &biased),
        ("single scale, defaults", &default),
    ] {
        eprintln!(
            "{what}: large bump radius {:+.1} %, small bumps' width {:+.1} %, elongation {:.2}, shift {:.2} px, {} lost, detail kept {:.3}",
            change(f.big_radius, input.big_radius),
            change(f.small_width, input.small_width),
            f.elongation,
            f.shift,
            f.lost,
            f.detail_kept
        );
    }
    assert!(
        input.elongation < 1.01 && input.shift < 0.05,
        "the input's bumps are round and centred: {input:?}"
    );
    // Multi-scale: both scales narrow; the small bumps stay round and in place.
    let big = change(multi.big_radius, input.big_radius);
    let small = change(multi.small_width, input.small_width);
    assert!(
        (big - -13.4).abs() < 1.0,
        "multi-scale large bump {big:+.1} %"
    );
    assert!(
        (small - -26.8).abs() < 2.0,
        "multi-scale small bumps {small:+.1} %"
    );
    assert!(
        multi.elongation < 1.04 && multi.shift < 0.25 && multi.lost == 0,
        "multi-scale: {multi:?}"
    );
    assert!(
        (multi.detail_kept - 0.799).abs() < 0.02,
        "multi-scale: {multi:?}"
    );
    // One analysis biased to large scales narrows the large bump too, but drags the small
    // ones along its flow by several pixels and smears them: almost none of the detail is
    // left where it was.
    assert!(
        change(biased.big_radius, input.big_radius) < -8.0,
        "biased: {biased:?}"
    );
    assert!(
        biased.shift > 5.0 && biased.elongation > 1.5 && biased.detail_kept < 0.05,
        "biased: {biased:?}"
    );
}

#[test]
fn the_shipped_two_scale_sample_is_the_closed_form() {
    use warpgraph_graph::PortType;
    use warpgraph_runtime::image_io::{Encoding, load_image};
    let path = warpgraph_runtime::testing::checkout().join("samples/synthetic/two_scales.png");
    let sample = load_image(&path, PortType::Color, Encoding::Srgb).expect("shipped sample");
    let exact = two_scales();
    assert_eq!((sample.width, sample.height), (W, H));
    let mut worst = 0.0f32;
    for y in 0..H {
        for x in 0..W {
            worst = worst.max((sample.get(x, y)[0] - exact.get(x, y)[0]).abs());
        }
    }
    // 16 bits, sRGB-encoded: a step is at most 1/65535 of the encoded range, about 4e-5
    // in linear light at the brightest.
    assert!(
        worst < 5e-5,
        "samples/synthetic/two_scales.png is off by {worst}"
    );
}
