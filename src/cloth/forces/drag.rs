//! Linear damping (drag against the still medium): `F = -c v`.
//!
//! Dissipates power `c |v|^2`; `observe` integrates it for the energy balance.

/// Add `-c v` for one row.
pub fn add_row(c: f64, v: [&[f64]; 3], f: [&mut [f64]; 3]) {
    for (fc, vc) in f.into_iter().zip(v) {
        for (fi, vi) in fc.iter_mut().zip(vc) {
            *fi -= c * vi;
        }
    }
}
