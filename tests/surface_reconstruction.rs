//! Poisson reconstruction of heights from normals (paper Sec. 4.3), checked against surfaces
//! whose heights are known exactly, and mean curvature against its closed form.

use warpgraph_runtime::ImageData;
use warpgraph_tests::run_node;

/// The encoded normal map, (n + 1) / 2, of heights given with their exact gradient
/// (computed in f64, x right, y down, z toward the viewer).
fn exact_normals(width: u32, height: u32, gradient: impl Fn(f64, f64) -> (f64, f64)) -> ImageData {
    ImageData::from_fn(width, height, 4, |x, y| {
        let (gx, gy) = gradient(x as f64 + 0.5, y as f64 + 0.5);
        let norm = (gx * gx + gy * gy + 1.0).sqrt();
        let n = [-gx / norm, -gy / norm, 1.0 / norm];
        [
            (0.5 * (n[0] + 1.0)) as f32,
            (0.5 * (n[1] + 1.0)) as f32,
            (0.5 * (n[2] + 1.0)) as f32,
            1.0,
        ]
    })
}

/// The largest and the mean difference between reconstructed and exact heights, both taken
/// with a zero mean, as fractions of the exact heights' range.
fn reconstruction_error(heights: &ImageData, exact: impl Fn(f64, f64) -> f64) -> (f64, f64) {
    let (w, h) = (heights.width, heights.height);
    let mut truth = Vec::new();
    let mut got = Vec::new();
    for y in 0..h {
        for x in 0..w {
            truth.push(exact(x as f64 + 0.5, y as f64 + 0.5));
            got.push(heights.get(x, y)[0] as f64);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (mt, mg) = (mean(&truth), mean(&got));
    let range = truth.iter().cloned().fold(f64::MIN, f64::max)
        - truth.iter().cloned().fold(f64::MAX, f64::min);
    let errors: Vec<f64> = truth
        .iter()
        .zip(&got)
        .map(|(t, g)| ((t - mt) - (g - mg)).abs() / range)
        .collect();
    (errors.iter().cloned().fold(0.0, f64::max), mean(&errors))
}

fn reconstruct(normals: ImageData, cycles: u32) -> (ImageData, ImageData) {
    let params = format!("\"cycles\": {cycles}");
    let heights = run_node(
        "normals_to_heights",
        &params,
        &[("normals", normals.clone())],
        "heights",
    );
    let residual = run_node(
        "normals_to_heights",
        &params,
        &[("normals", normals)],
        "residual",
    );
    (heights, residual)
}

fn rms(image: &ImageData) -> f64 {
    let sum: f64 = image.pixels.iter().map(|v| (*v as f64).powi(2)).sum();
    (sum / image.pixels.len() as f64).sqrt()
}

/// A Gaussian bump of 40 px height and sigma 24 px on flat ground, off centre.
fn bump(x: f64, y: f64) -> f64 {
    40.0 * (-((x - 110.0).powi(2) + (y - 90.0).powi(2)) / (2.0 * 24.0 * 24.0)).exp()
}

fn bump_gradient(x: f64, y: f64) -> (f64, f64) {
    let b = bump(x, y) / (24.0 * 24.0);
    (-(x - 110.0) * b, -(y - 90.0) * b)
}

#[test]
fn a_gaussian_bump_is_reconstructed_from_its_exact_normals() {
    let (heights, residual) = reconstruct(exact_normals(256, 192, bump_gradient), 16);
    let (error, _) = reconstruction_error(&heights, bump);
    eprintln!(
        "bump: error {error:.5} of the range, residual {:.2e}",
        rms(&residual)
    );
    // Measured 0.00022 (0.022 % of the 40 px range; the paper's use needs 0.5 %).
    assert!(error < 0.0004, "error {:.5} of the height range", error);
    // The lowest height is zero by default, and the ground around the bump is flat.
    let lowest = heights.pixels.iter().cloned().fold(f32::MAX, f32::min);
    assert!(lowest.abs() < 1e-4, "lowest height {lowest}");
    // Measured 9e-7 (slope units) after 16 cycles.
    assert!(rms(&residual) < 2e-6, "residual {}", rms(&residual));
}

/// A sphere of radius `r` centred `depth` px below the ground at (100, 80): the cap above the
/// ground, flat ground around it when the cap is smaller than the image.
#[derive(Clone, Copy)]
struct SphereCap {
    r: f64,
    depth: f64,
}

impl SphereCap {
    fn z(self, x: f64, y: f64) -> f64 {
        (self.r * self.r - (x - 100.0).powi(2) - (y - 80.0).powi(2))
            .max(0.0)
            .sqrt()
    }

    fn height(self, x: f64, y: f64) -> f64 {
        (self.z(x, y) - self.depth).max(0.0)
    }

    fn gradient(self, x: f64, y: f64) -> (f64, f64) {
        let z = self.z(x, y);
        if z <= self.depth {
            (0.0, 0.0)
        } else {
            (-(x - 100.0) / z, -(y - 80.0) / z)
        }
    }
}

#[test]
fn a_sphere_cap_is_reconstructed_from_its_exact_normals() {
    // A cap filling the image: radius 160 px, slopes up to 0.86 in the corners.
    let cap = SphereCap {
        r: 160.0,
        depth: 0.0,
    };
    let (got, _) = reconstruct(exact_normals(200, 160, |x, y| cap.gradient(x, y)), 16);
    let (error, _) = reconstruction_error(&got, |x, y| cap.height(x, y));
    eprintln!("cap filling the image: error {error:.5} of the range");
    // Measured 0.00002.
    assert!(error < 0.0001, "error {:.5} of the height range", error);
}

#[test]
fn a_sphere_cap_on_flat_ground_is_reconstructed_but_for_its_rim() {
    // Radius 70 px cut 35 px above its centre: 35 px high, 121 px across, slopes up to
    // tan(60 deg) at the rim, where they fall to 0. Slopes sampled at pixel centres cannot
    // tell where in a pixel that kink lies, so the faces across the rim carry up to half a
    // pixel's slope of error, all the same way round: an exact least-squares solve of the
    // same equations in f64 leaves 1.06 % there too. Elsewhere the error is tiny.
    let cap = SphereCap {
        r: 70.0,
        depth: 35.0,
    };
    let (got, _) = reconstruct(exact_normals(200, 160, |x, y| cap.gradient(x, y)), 16);
    let (error, mean_error) = reconstruction_error(&got, |x, y| cap.height(x, y));
    eprintln!("cap on the ground: largest error {error:.5} of the range");
    assert!(
        error < 0.0115,
        "largest error {:.4} of the height range",
        error
    );
    eprintln!("cap on the ground: mean error {mean_error:.5} of the range");
    // Measured 0.00070, as the f64 solve.
    assert!(
        mean_error < 0.0008,
        "mean error {mean_error:.5} of the height range"
    );
}

#[test]
fn each_v_cycle_shrinks_the_residual_on_odd_sizes_too() {
    // 101 x 67 halves unevenly at every level.
    let gradient = |x: f64, y: f64| bump_gradient(x + 60.0, y + 40.0);
    let normals = exact_normals(101, 67, gradient);
    let residuals: Vec<f64> = [1, 2, 4, 8]
        .iter()
        .map(|&c| rms(&reconstruct(normals.clone(), c).1))
        .collect();
    // Measured 0.031, 0.0089, 0.0015, 0.00017: a factor of 0.3 to 0.4 a cycle.
    eprintln!("residuals after 1, 2, 4, 8 cycles: {residuals:?}");
    for pair in residuals.windows(2) {
        assert!(
            pair[1] < 0.5 * pair[0],
            "residuals over 1, 2, 4, 8 cycles: {residuals:?}"
        );
    }
}

fn heights_image(width: u32, height: u32, heights: impl Fn(f64, f64) -> f64) -> ImageData {
    ImageData::from_fn(width, height, 1, |x, y| {
        [
            heights(x as f64 + 0.5, y as f64 + 0.5) as f32,
            0.0,
            0.0,
            0.0,
        ]
    })
}

#[test]
fn mean_curvature_matches_its_closed_form_on_a_sphere_and_a_gaussian_bump() {
    let sphere = SphereCap {
        r: 160.0,
        depth: 0.0,
    };
    let curvature = run_node(
        "mean_curvature",
        "",
        &[(
            "heights",
            heights_image(200, 160, |x, y| sphere.height(x, y)),
        )],
        "curvature",
    );
    let mut worst = 0.0f64;
    for y in 2..158 {
        for x in 2..198 {
            let k = curvature.get(x, y)[0] as f64;
            worst = worst.max((k * 160.0 - 1.0).abs());
        }
    }
    eprintln!("sphere: mean curvature within {worst:.5} of 1 / R");
    // Measured 0.0040, in the corners: the central differences' truncation, where the
    // slopes are steepest.
    assert!(
        worst < 0.0045,
        "mean curvature off 1 / R by {worst:.5} of it"
    );

    // Near the top of h = A exp(-r^2 / (2 s^2)), from its exact derivatives in f64.
    let curvature = run_node(
        "mean_curvature",
        "",
        &[("heights", heights_image(256, 192, bump))],
        "curvature",
    );
    let (x, y) = (109.5 - 110.0, 89.5 - 90.0);
    let s2 = 24.0f64 * 24.0;
    let h = bump(109.5, 89.5);
    let (hx, hy) = (-x * h / s2, -y * h / s2);
    let hxx = h * (x * x / s2 - 1.0) / s2;
    let hyy = h * (y * y / s2 - 1.0) / s2;
    let hxy = h * x * y / (s2 * s2);
    let g = 1.0 + hx * hx + hy * hy;
    let expected = -((1.0 + hy * hy) * hxx - 2.0 * hx * hy * hxy + (1.0 + hx * hx) * hyy)
        / (2.0 * g.powf(1.5));
    let top = curvature.get(109, 89)[0] as f64;
    eprintln!("bump: H near the top {top:.6}, exact {expected:.6}");
    // Central differences of a Gaussian of sigma 24 px: hxx is off by h'''' / 12, 0.04 %.
    assert!(
        (top / expected - 1.0).abs() < 0.0006,
        "H near the top {top}, exact {expected}"
    );
}
