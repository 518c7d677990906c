//! Aerodynamic wind: drag and lift per triangle on the relative wind (the
//! second wind model, beside the report's viscous one in `wind`).
//!
//! For a triangle of area `A` and unit normal `n` moving at the mean
//! velocity `v` of its corners, in air of density `rho` blowing at `u`, the
//! relative wind is `w = u - v`. With `sin(alpha) = |n . w| / |w|` (alpha
//! the angle between the wind and the triangle's plane) and the dynamic
//! pressure `q = rho |w|² / 2`:
//!
//! ```text
//! drag = C_d q A sin(alpha) w / |w|                = (rho/2) C_d A |n . w| w
//! lift = C_l q A sin(alpha) cos(alpha) l           = (rho/2) C_l A (n . w) / |w| (|w|² n - (n . w) w)
//! ```
//!
//! `l` is the unit vector across the wind in the plane of `n` and `w`, on
//! the side the plate deflects the air from: drag runs along the relative
//! wind, lift across it; both vanish edge on, lift also face on, and it is
//! largest at 45°. Both scale with the area and with `|w|²`. Neither
//! depends on which way `n` points. This is the flat-plate model of
//! cloth-in-wind papers (e.g. Keckeisen et al. 2004, "Modelling effects of
//! wind fields in cloth animations"), with constant coefficients.
//!
//! Each corner gets a third of its triangle's force, so the power of the
//! wind on the cloth is `sum F . v_mean` over the triangles; the energy
//! books integrate it (`wind_work`) as they do the viscous model's.
//! Forces are gathered in the triangle list's order, serially: the result
//! does not depend on the thread count. A chain (`nx = 1` or `ny = 1`) has
//! no triangles and feels no wind.

use nalgebra::Vector3;

use crate::cloth::params::Aero;
use crate::cloth::state::Field3;

/// The aerodynamic force on one triangle with corners `p` (m) moving at
/// `v_mean` (m/s) in wind `u` (m/s), N.
pub fn triangle_force(
    aero: &Aero,
    p: [Vector3<f64>; 3],
    v_mean: Vector3<f64>,
    u: Vector3<f64>,
) -> Vector3<f64> {
    let cross = (p[1] - p[0]).cross(&(p[2] - p[0]));
    let twice_area = cross.norm();
    let w = u - v_mean;
    let speed = w.norm();
    if twice_area == 0.0 || speed == 0.0 {
        return Vector3::zeros();
    }
    let area = 0.5 * twice_area;
    let n = cross / twice_area;
    let nw = n.dot(&w);
    let half_rho_a = 0.5 * aero.air_density * area;
    let drag = w * (half_rho_a * aero.drag * nw.abs());
    let lift = (n * (speed * speed) - w * nw) * (half_rho_a * aero.lift * nw / speed);
    drag + lift
}

/// The per-particle aerodynamic force of every triangle in `triangles` at
/// positions `x` and velocities `v`, into `out`, N. Pinned corners count
/// for the triangle's velocity; they feel their share, which their
/// `1/m = 0` ignores.
pub fn gather(
    aero: &Aero,
    u: Vector3<f64>,
    triangles: &[[u32; 3]],
    x: &Field3,
    v: &Field3,
    out: &mut Field3,
) {
    out.fill_zero();
    for t in triangles {
        let [a, b, c] = t.map(|q| q as usize);
        let v_mean = (v.get(a) + v.get(b) + v.get(c)) / 3.0;
        let f = triangle_force(aero, [x.get(a), x.get(b), x.get(c)], v_mean, u) / 3.0;
        for q in [a, b, c] {
            out.set(q, out.get(q) + f);
        }
    }
}
