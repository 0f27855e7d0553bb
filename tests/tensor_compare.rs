//! `tensor_compare` against values known in closed form and an f64 computation written from
//! the definitions (Pearson correlation per shift, eigenvectors from the tensor's angle).

use warpgraph_runtime::ImageData;
use warpgraph_tests::run_node_outputs;

const W: u32 = 72;
const H: u32 = 56;

const OUTPUTS: [&str; 6] = [
    "orientation",
    "correlation",
    "correlogram",
    "orientation_mean",
    "correlation_mean",
    "best_shift",
];

struct Compared {
    orientation: ImageData,
    correlation: ImageData,
    correlogram: ImageData,
    orientation_mean: f32,
    correlation_mean: f32,
    best_shift: [f32; 2],
}

fn compare(a: &ImageData, b: &ImageData, mask: Option<&ImageData>, max_shift: u32) -> Compared {
    let mut inputs = vec![("a", a.clone()), ("b", b.clone())];
    if let Some(m) = mask {
        inputs.push(("mask", m.clone()));
    }
    let params = format!("\"max_shift\": {max_shift}");
    let mut out = run_node_outputs("tensor_compare", &params, &inputs, &OUTPUTS).into_iter();
    let mut next = || out.next().expect("every output read");
    let (orientation, correlation, correlogram) = (next(), next(), next());
    let orientation_mean = next().get(0, 0)[0];
    let correlation_mean = next().get(0, 0)[0];
    let shift = next().get(0, 0);
    Compared {
        orientation,
        correlation,
        correlogram,
        orientation_mean,
        correlation_mean,
        best_shift: [shift[0], shift[1]],
    }
}

/// A tensor field with structure at several orientations: the outer product of a smooth
/// vector field plus a little isotropic part, evaluated at a continuous position.
fn tensor_at(x: f64, y: f64) -> [f64; 3] {
    let gx = (0.21 * x + 0.8 * (0.1 * y).sin()).cos();
    let gy = (0.17 * y).sin() + 0.3 * (0.05 * x * y / 10.0).cos();
    let iso = 0.02 + 0.01 * (0.3 * x).sin().powi(2);
    [gx * gx + iso, gx * gy, gy * gy + iso]
}

fn field(f: impl Fn(f64, f64) -> [f64; 3]) -> ImageData {
    ImageData::from_fn(W, H, 4, |x, y| {
        let t = f(x as f64, y as f64);
        [t[0] as f32, t[1] as f32, t[2] as f32, 0.0]
    })
}

/// The largest eigenvalue and the angle of its eigenvector, from the tensor's own angle.
fn eigen(t: [f32; 4]) -> (f64, f64) {
    let (a, b, c) = (t[0] as f64, t[1] as f64, t[2] as f64);
    let l_max = 0.5 * (a + c) + (0.25 * (a - c) * (a - c) + b * b).sqrt();
    (l_max, 0.5 * (2.0 * b).atan2(a - c))
}

/// Which pixels have a major direction in both fields: eigenvalues apart by more than a
/// thousandth of the field's mean l_max over the mask (the node's rule).
fn defined(a: &ImageData, b: &ImageData, mask: &dyn Fn(u32, u32) -> f64) -> Vec<bool> {
    let spread = |t: [f32; 4]| {
        let (p, q, r) = (t[0] as f64, t[1] as f64, t[2] as f64);
        ((p - r) * (p - r) + 4.0 * q * q).sqrt()
    };
    let mean = |f: &ImageData| {
        let (mut sum, mut n) = (0.0, 0.0);
        for y in 0..H {
            for x in 0..W {
                sum += mask(x, y) * eigen(f.get(x, y)).0;
                n += mask(x, y);
            }
        }
        sum / n
    };
    let (ma, mb) = (mean(a), mean(b));
    (0..W * H)
        .map(|i| {
            let (x, y) = (i % W, i / W);
            spread(a.get(x, y)) > 1e-3 * ma && spread(b.get(x, y)) > 1e-3 * mb
        })
        .collect()
}

/// The weighted Pearson correlation of l_max of `a` at p and of `b` at p + s, over the
/// pixels whose p + s lies inside, in f64.
fn pearson(a: &ImageData, b: &ImageData, mask: &dyn Fn(u32, u32) -> f64, s: (i64, i64)) -> f64 {
    let (mut n, mut sa, mut sb, mut saa, mut sbb, mut sab) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for y in 0..H {
        for x in 0..W {
            let (qx, qy) = (x as i64 + s.0, y as i64 + s.1);
            if qx < 0 || qy < 0 || qx >= W as i64 || qy >= H as i64 {
                continue;
            }
            let w = mask(x, y);
            let la = eigen(a.get(x, y)).0;
            let lb = eigen(b.get(qx as u32, qy as u32)).0;
            n += w;
            sa += w * la;
            sb += w * lb;
            saa += w * la * la;
            sbb += w * lb * lb;
            sab += w * la * lb;
        }
    }
    let (ma, mb) = (sa / n, sb / n);
    (sab / n - ma * mb) / ((saa / n - ma * ma) * (sbb / n - mb * mb)).sqrt()
}

#[test]
fn a_shifted_copy_is_found_at_its_shift_with_correlation_one() {
    let a = field(tensor_at);
    // b is a moved by (2, -1): b at p + (2, -1) is a at p.
    let b = field(|x, y| tensor_at(x - 2.0, y + 1.0));
    let c = compare(&a, &b, None, 4);
    assert_eq!(c.best_shift, [2.0, -1.0]);
    assert!(
        (c.correlation_mean - 1.0).abs() < 1e-4,
        "correlation {}",
        c.correlation_mean
    );
    // Every other shift correlates less, as the f64 computation says, to 1e-4.
    assert_eq!((c.correlogram.width, c.correlogram.height), (9, 9));
    let mut worst = 0.0f64;
    for sy in -4i64..=4 {
        for sx in -4i64..=4 {
            let gpu = c.correlogram.get((sx + 4) as u32, (sy + 4) as u32)[0] as f64;
            let exact = pearson(&a, &b, &|_, _| 1.0, (sx, sy));
            worst = worst.max((gpu - exact).abs());
            if (sx, sy) != (2, -1) {
                assert!(gpu < 0.999, "shift ({sx}, {sy}) correlates {gpu}");
            }
        }
    }
    assert!(worst < 1e-4, "correlogram off the f64 values by {worst}");
}

#[test]
fn rotated_tensors_have_the_cosine_of_the_rotation_as_similarity() {
    // b is a with every tensor turned by phi(x, y): R T R^T. Its eigenvalues are a's, so the
    // unshifted correlation is 1, and the similarity at each pixel is |cos phi|.
    let phi = |x: f64, y: f64| 0.03 * x + 0.02 * y;
    let a = field(tensor_at);
    let b = field(|x, y| {
        let [xx, xy, yy] = tensor_at(x, y);
        let (c, s) = (phi(x, y).cos(), phi(x, y).sin());
        [
            c * c * xx - 2.0 * c * s * xy + s * s * yy,
            c * s * (xx - yy) + (c * c - s * s) * xy,
            s * s * xx + 2.0 * c * s * xy + c * c * yy,
        ]
    });
    let c = compare(&a, &b, None, 2);
    assert_eq!(c.best_shift, [0.0, 0.0]);
    assert!((c.correlation_mean - 1.0).abs() < 1e-4);
    let counted = defined(&a, &b, &|_, _| 1.0);
    let (mut worst, mut total, mut n) = (0.0f64, 0.0f64, 0.0f64);
    for y in 0..H {
        for x in 0..W {
            let exact = if counted[(y * W + x) as usize] {
                phi(x as f64, y as f64).cos().abs()
            } else {
                0.0
            };
            worst = worst.max((c.orientation.get(x, y)[0] as f64 - exact).abs());
            total += exact;
            n += if counted[(y * W + x) as usize] {
                1.0
            } else {
                0.0
            };
        }
    }
    assert!(
        worst < 1e-4,
        "per-pixel similarity off |cos phi| by {worst}"
    );
    assert!(n > 0.9 * (W * H) as f64, "most pixels have a direction");
    let mean = total / n;
    assert!(
        (c.orientation_mean as f64 - mean).abs() < 1e-5,
        "mean similarity {} against {mean}",
        c.orientation_mean
    );
}

#[test]
fn a_grey_mask_weights_every_sum() {
    let a = field(tensor_at);
    let b = field(|x, y| {
        let t = tensor_at(x + 1.0, y);
        [t[0] + 0.2 * (0.4 * y).sin().powi(2), t[1], t[2] + 0.05]
    });
    let weight = |x: u32, y: u32| -> f64 {
        if x < W / 2 {
            1.0
        } else if y < H / 2 {
            0.25
        } else {
            0.0
        }
    };
    let mask = ImageData::from_fn(W, H, 1, |x, y| [weight(x, y) as f32, 0.0, 0.0, 0.0]);
    let c = compare(&a, &b, Some(&mask), 3);
    // The correlogram, shift by shift, and its best value.
    let mut best = (f64::MIN, (0, 0));
    let mut worst = 0.0f64;
    for sy in -3i64..=3 {
        for sx in -3i64..=3 {
            let exact = pearson(&a, &b, &weight, (sx, sy));
            let gpu = c.correlogram.get((sx + 3) as u32, (sy + 3) as u32)[0] as f64;
            worst = worst.max((gpu - exact).abs());
            if exact > best.0 {
                best = (exact, (sx, sy));
            }
        }
    }
    assert!(worst < 1e-4, "correlogram off the f64 values by {worst}");
    assert_eq!(c.best_shift, [best.1.0 as f32, best.1.1 as f32]);
    assert!((c.correlation_mean as f64 - best.0).abs() < 1e-4);
    // The per-pixel map averages to the correlation over the pixels counted.
    let (mut sum, mut n) = (0.0f64, 0.0f64);
    let (mut osum, mut on) = (0.0f64, 0.0f64);
    let counted = defined(&a, &b, &weight);
    for y in 0..H {
        for x in 0..W {
            let inside = (x as i64 + best.1.0) >= 0
                && (x as i64 + best.1.0) < W as i64
                && (y as i64 + best.1.1) >= 0
                && (y as i64 + best.1.1) < H as i64;
            if inside {
                sum += weight(x, y) * c.correlation.get(x, y)[0] as f64;
                n += weight(x, y);
            }
            if counted[(y * W + x) as usize] {
                let (ta, tb) = (eigen(a.get(x, y)).1, eigen(b.get(x, y)).1);
                osum += weight(x, y) * (ta - tb).cos().abs();
                on += weight(x, y);
            }
        }
    }
    assert!(
        (sum / n - best.0).abs() < 1e-3,
        "the correlation map averages to {} against {}",
        sum / n,
        best.0
    );
    assert!(
        (c.orientation_mean as f64 - osum / on).abs() < 1e-4,
        "mean similarity {} against {}",
        c.orientation_mean,
        osum / on
    );
}

#[test]
fn an_empty_mask_gives_zeros_not_nan() {
    let a = field(tensor_at);
    let mask = ImageData::from_fn(W, H, 1, |_, _| [0.0; 4]);
    let c = compare(&a, &a, Some(&mask), 1);
    assert_eq!(c.orientation_mean, 0.0);
    assert_eq!(c.correlation_mean, 0.0);
    assert_eq!(c.best_shift, [0.0, 0.0]);
    assert!(c.correlation.pixels.iter().all(|v| v.is_finite()));
    assert!(c.correlogram.pixels.iter().all(|v| *v == 0.0));
}

/// The tensor field of an image that is constant but for rounding (a few ULPs of f32 make
/// gradients of ~1e-9, tensors of ~1e-17): no direction and no correlation, as a truly
/// constant field, whatever the GPU's rounding.
#[test]
fn a_field_flat_but_for_rounding_compares_as_flat() {
    let b = field(tensor_at);
    let noise = ImageData::from_fn(W, H, 4, |x, y| {
        let u = ((x * 7919 + y * 104_729) % 997) as f64 / 997.0;
        let g = 1e-9 * (u - 0.5);
        let h = 1e-9 * ((x + 3 * y) % 5) as f64;
        [(g * g) as f32, (g * h) as f32, (h * h) as f32, 0.0]
    });
    let c = compare(&noise, &b, None, 2);
    assert_eq!(c.orientation_mean, 0.0);
    assert_eq!(c.correlation_mean, 0.0);
    assert_eq!(c.best_shift, [0.0, 0.0]);
    assert!(c.orientation.pixels.iter().all(|v| *v == 0.0));
}

/// `graphs/fig6_compare.ron` on the bundled synthetic object with each shipped lit sphere:
/// the figures docs/ALGORITHM-NOTES.md states (orientation similarity, eigenvalue
/// cross-correlation, sigma 3, shifts up to 4 px), within 0.005.
#[test]
fn fig6_figures_on_the_synthetic_object() {
    use warpgraph_graph::{Graph, PortType};
    use warpgraph_runtime::image_io::{Encoding, load_image};
    let checkout = warpgraph_runtime::testing::checkout();
    let path = checkout.join("graphs/fig6_compare.ron");
    let mut engine = warpgraph_runtime::testing::project_engine();
    engine.set_graph(
        Graph::load(&path).expect("shipped graph"),
        &checkout.join("graphs"),
    );
    // (lit sphere, orientation similarity, eigenvalue correlation) as measured.
    for (sphere, orientation, correlation) in [
        ("glossy", 0.8421, 0.4352),
        ("matte", 0.8025, 0.7236),
        ("banded", 0.8323, 0.0879),
        ("sharp_highlight", 0.7847, 0.0763),
        ("frontal", 0.8401, 0.4920),
        ("back_light", 0.7037, 0.1841),
    ] {
        let file = checkout.join(format!("samples/lit_spheres/{sphere}.png"));
        let image = load_image(&file, PortType::Color, Encoding::Srgb).expect("shipped sphere");
        engine.set_image("matcap", image);
        let o = warpgraph_tests::read_port(&mut engine, "compare.orientation_mean").get(0, 0)[0];
        let c = warpgraph_tests::read_port(&mut engine, "compare.correlation_mean").get(0, 0)[0];
        eprintln!("{sphere}: orientation similarity {o:.4}, eigenvalue correlation {c:.4}");
        assert!(
            (o - orientation).abs() < 0.005,
            "{sphere}: orientation similarity {o}"
        );
        assert!(
            (c - correlation).abs() < 0.005,
            "{sphere}: eigenvalue correlation {c}"
        );
    }
}
