//! Each basic node kind on the GPU against its CPU reference, on small images.
//!
//! Tolerances: 1e-5 for exact per-pixel arithmetic (the shader and Rust compute the same f32
//! operations), 2e-4 for filters whose weights the shader builds by a recurrence and sums in
//! a different order than the reference.

use warpgraph_runtime::ImageData;
use warpgraph_tests::{assert_close, reference, run_node, test_pattern};

const EXACT: f32 = 1e-5;
const FILTER: f32 = 2e-4;

#[test]
fn gaussian_blur_matches_the_reference_for_small_and_large_sigmas() {
    let img = test_pattern(48, 36);
    for sigma in [0.0, 0.6, 1.0, 2.5, 7.0, 20.0] {
        let gpu = run_node(
            "gaussian_blur",
            &format!("\"sigma\": {sigma:.1}"),
            &[("input", img.clone())],
            "output",
        );
        assert_close(
            &gpu,
            &reference::gaussian_blur(&img, sigma),
            FILTER,
            &format!("blur sigma {sigma}"),
        );
    }
}

#[test]
fn a_blur_preserves_a_constant_image() {
    let flat = ImageData::from_fn(20, 20, 4, |_, _| [0.3, 0.6, 0.9, 1.0]);
    let gpu = run_node(
        "gaussian_blur",
        "\"sigma\": 5.0",
        &[("input", flat.clone())],
        "output",
    );
    assert_close(&gpu, &flat, 1e-5, "blurred constant");
}

#[test]
fn luminance_matches_rec709_weights() {
    // Pure red, green and blue, and white: ITU-R BT.709's weights 0.2126, 0.7152, 0.0722.
    let primaries = ImageData::from_fn(4, 1, 4, |x, _| {
        let mut p = [0.0, 0.0, 0.0, 1.0];
        match x {
            3 => p = [1.0; 4],
            c => p[c as usize] = 1.0,
        }
        p
    });
    let gpu = run_node("luminance", "", &[("input", primaries)], "output");
    for (x, weight) in [0.2126, 0.7152, 0.0722, 1.0].iter().enumerate() {
        let got = gpu.get(x as u32, 0)[0];
        assert!(
            (got - weight).abs() < 1e-6,
            "pixel {x}: {got}, expected {weight}"
        );
    }
    let img = test_pattern(31, 17);
    let gpu = run_node("luminance", "", &[("input", img.clone())], "output");
    assert_close(&gpu, &reference::luminance(&img), EXACT, "luminance");
}

#[test]
fn arithmetic_matches_for_every_operation_with_an_image_or_a_constant() {
    let a = test_pattern(19, 13);
    let b = ImageData::from_fn(19, 13, 4, |x, y| {
        [
            x as f32 * 0.1,
            0.5,
            if y % 3 == 0 { 0.0 } else { 2.0 },
            0.25,
        ]
    });
    let value = [0.5, -1.0, 0.0, 2.0];
    for op in [
        "add",
        "subtract",
        "multiply",
        "divide",
        "minimum",
        "maximum",
        "difference",
    ] {
        let params = format!("\"operation\": \"{op}\", \"gain\": 1.5");
        let gpu = run_node(
            "arithmetic",
            &params,
            &[("a", a.clone()), ("b", b.clone())],
            "output",
        );
        assert_close(
            &gpu,
            &reference::arithmetic(&a, Some(&b), op, value, 1.5),
            EXACT,
            op,
        );
        let params = format!("\"operation\": \"{op}\", \"value\": [0.5, -1.0, 0.0, 2.0]");
        let gpu = run_node("arithmetic", &params, &[("a", a.clone())], "output");
        assert_close(
            &gpu,
            &reference::arithmetic(&a, None, op, value, 1.0),
            EXACT,
            &format!("{op} with a constant"),
        );
    }
}

#[test]
fn mix_matches_with_and_without_a_mask() {
    let a = test_pattern(24, 16);
    let b = ImageData::from_fn(24, 16, 4, |x, _| [1.0, 0.0, x as f32 / 24.0, 1.0]);
    let gpu = run_node(
        "mix",
        "\"amount\": 0.3",
        &[("a", a.clone()), ("b", b.clone())],
        "output",
    );
    assert_close(&gpu, &reference::mix(&a, &b, None, 0.3), EXACT, "mix");
    let mask = ImageData::from_fn(24, 16, 1, |x, y| {
        [((x + y) % 5) as f32 / 4.0, 0.0, 0.0, 0.0]
    });
    let gpu = run_node(
        "mix",
        "\"amount\": 0.8",
        &[("a", a.clone()), ("b", b.clone()), ("mask", mask.clone())],
        "output",
    );
    assert_close(
        &gpu,
        &reference::mix(&a, &b, Some(&mask), 0.8),
        EXACT,
        "masked mix",
    );
}

#[test]
fn constant_fills_an_image_of_the_requested_size() {
    let gpu = run_node(
        "constant",
        "\"color\": [0.25, 0.5, 0.75, 1.0], \"width\": 13, \"height\": 5",
        &[],
        "output",
    );
    let expected = ImageData::from_fn(13, 5, 4, |_, _| [0.25, 0.5, 0.75, 1.0]);
    assert_close(&gpu, &expected, 0.0, "constant");
}

#[test]
fn resize_matches_the_reference_when_shrinking_and_enlarging() {
    let img = test_pattern(40, 30);
    for scale in [0.5f64, 0.3, 0.77, 1.0, 1.6, 2.0] {
        let gpu = run_node(
            "resize",
            &format!("\"scale\": {scale}"),
            &[("input", img.clone())],
            "output",
        );
        let (w, h) = ((40.0 * scale).round() as u32, (30.0 * scale).round() as u32);
        assert_eq!((gpu.width, gpu.height), (w, h), "scale {scale}");
        assert_close(
            &gpu,
            &reference::resize(&img, w, h),
            FILTER,
            &format!("resize x{scale}"),
        );
    }
}

#[test]
fn shrinking_by_an_integer_factor_averages_blocks_exactly() {
    let img = ImageData::from_fn(8, 4, 4, |x, y| [(x + 8 * y) as f32, 0.0, 0.0, 1.0]);
    let gpu = run_node("resize", "\"scale\": 0.5", &[("input", img)], "output");
    // Block (0,0) holds 0, 1, 8, 9.
    assert!((gpu.get(0, 0)[0] - 4.5).abs() < 1e-5, "{:?}", gpu.get(0, 0));
    assert!((gpu.get(3, 1)[0] - (22.0 + 23.0 + 30.0 + 31.0) / 4.0).abs() < 1e-5);
}
