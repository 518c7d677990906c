//! Gravity: `F = m g` on every particle.

/// Set `f` to the weight `m g` (gravity is the first force of a row).
pub fn set_row(mass: f64, g: [f64; 3], f: [&mut [f64]; 3]) {
    for (fc, gc) in f.into_iter().zip(g) {
        fc.fill(mass * gc);
    }
}

/// Set `f` to the weights `m_i g` of particles of masses `m`.
pub fn set_row_of(m: &[f64], g: [f64; 3], f: [&mut [f64]; 3]) {
    for (fc, gc) in f.into_iter().zip(g) {
        for (fi, mi) in fc.iter_mut().zip(m) {
            *fi = mi * gc;
        }
    }
}
