// Gaussian weights computed on the fly. A kernel of standard deviation `sigma` pixels is
// truncated at 3 sigma. Weights come from a multiplicative recurrence rather than one exp()
// per tap (and never from a constant array, which Mesa indexes slowly):
//   g(x) = exp(-x^2 / (2 sigma^2)),  g(x + 1) = g(x) * r(x),  r(x + 1) = r(x) * q,
//   with r(0) = exp(-1 / (2 sigma^2)) and q = exp(-1 / sigma^2).

fn gaussian_radius(sigma: f32) -> i32 {
    return i32(ceil(3.0 * sigma));
}

struct GaussianWeights {
    weight: f32,
    ratio: f32,
    ratio_step: f32,
}

// Starts at x = 0 (weight 1).
fn gaussian_weights(sigma: f32) -> GaussianWeights {
    let a = 1.0 / (2.0 * sigma * sigma);
    return GaussianWeights(1.0, exp(-a), exp(-2.0 * a));
}

// Advances to the next integer offset and returns its weight.
fn gaussian_next(w: ptr<function, GaussianWeights>) -> f32 {
    (*w).weight = (*w).weight * (*w).ratio;
    (*w).ratio = (*w).ratio * (*w).ratio_step;
    return (*w).weight;
}
