//! Beeman's predictor-corrector, exactly as the report gives it.
//!
//! ```text
//! x(t+dt)      = x + v dt + (2/3) a dt² - (1/6) a(t-dt) dt²
//! v_pred(t+dt) = v + (3/2) a dt - (1/2) a(t-dt) dt
//! a(t+dt)      = F(x(t+dt), v_pred(t+dt)) / m
//! v(t+dt)      = v + (5/12) a(t+dt) dt + (2/3) a dt - (1/12) a(t-dt) dt
//! ```
//!
//! One force evaluation per step. The corrector is the third-order
//! Adams-Moulton formula (Beeman's 1976 original corrects with
//! `(1/3, 5/6, -1/6)`, which makes positions those of Verlet; this form does
//! not), so positions and velocities both converge at third order, as the
//! tests measure. The price: it is not symplectic. On the oscillator
//! `a = -omega^2 x` each step scales the amplitude by about
//! `1 - (omega dt)^4 / 24` (a slow numerical damping, 4e-6 per step at
//! `omega dt = 0.1`) and it is stable only for `omega dt < sqrt 3`, not 2.
//! Velocity-dependent forces (drag, wind, dampers) see the predicted velocity.
//!
//! Bootstrap (the report's `eulerPos`/`eulerVel`): the first step needs
//! `a(-dt)`, found by one Euler step backwards from the initial state:
//! `x(-dt) = x - v dt + a dt²/2`, `v(-dt) = v - a dt`, `a(-dt) = F(x(-dt), v(-dt)) / m`.
//!
//! Reference: D. Beeman, J. Comput. Phys. 20 (1976) 130; the
//! predictor-corrector form as in Allen & Tildesley, *Computer Simulation of
//! Liquids*.
//!
//! Implementation: one parallel pass per step. The prediction for step
//! n + 1 is made while step n is corrected, row by row, into buffers of its
//! own (`x_next`, `v_pred`), so a pass reads the predicted positions of the
//! step it evaluates and writes the next prediction without any row
//! waiting for another. The per-row power sums for the energy books are
//! formed in the same pass. The arithmetic is exactly the four lines above.

use rayon::prelude::*;

use super::{Integrator, Resume, zip2_mut};
use crate::cloth::checkpoint::{CheckpointError, Reader, Writer};
use crate::cloth::forces::ForceModel;
use crate::cloth::par::{MESH_SPAN, spans_mut};
use crate::cloth::spec::Method;
use crate::cloth::state::{Field3, State, split_row, split_row_mut};

/// Beeman state: accelerations now and one step back, the prediction of
/// the coming step, scratch.
#[derive(Debug, Clone)]
pub struct Beeman {
    a: Field3,
    a_prev: Field3,
    a_next: Field3,
    /// Predicted positions of the coming step.
    x_next: Field3,
    /// Predicted velocities of the coming step, and the buffer the pass
    /// writes the following prediction into.
    v_pred: Field3,
    v_pred_next: Field3,
    /// Per block: one row of predicted velocities and one of new
    /// accelerations (the pass without spring dampers).
    rows: Vec<f64>,
    /// A mesh's power sums, per span of vertices.
    span_power: Vec<[f64; 2]>,
    started: bool,
}

impl Beeman {
    pub fn new(nx: usize, ny: usize) -> Self {
        let z = Field3::zeros(nx, ny);
        Self {
            a: z.clone(),
            a_prev: z.clone(),
            a_next: z.clone(),
            x_next: z.clone(),
            v_pred: z.clone(),
            v_pred_next: z,
            rows: Vec::new(),
            span_power: Vec::new(),
            started: false,
        }
    }

    /// The report's Euler bootstrap for `a(-dt)`, then the first prediction.
    fn bootstrap(&mut self, s: &State, forces: &mut ForceModel, dt: f64) {
        forces.accelerations(&s.x, &s.v, &mut self.a);
        // x(-dt) into x_next, v(-dt) into v_pred (both scratch here).
        let chunk = forces.split.elems;
        let (x, v, a) = (s.x.flat(), s.v.flat(), self.a.flat());
        zip2_mut(chunk, &mut self.x_next, &mut self.v_pred, |o, xp, vp| {
            for m in 0..xp.len() {
                xp[m] = x[o + m] - v[o + m] * dt + 0.5 * a[o + m] * dt * dt;
                vp[m] = v[o + m] - a[o + m] * dt;
            }
        });
        forces.accelerations(&self.x_next, &self.v_pred, &mut self.a_prev);
        self.size_rows(s, forces);
        self.predict(s, forces, dt);
        self.started = true;
    }

    /// The per-block row buffers for `pass`.
    fn size_rows(&mut self, s: &State, forces: &ForceModel) {
        let blocks = s.x.ny().div_ceil(forces.split.rows);
        self.rows.resize(blocks * 2 * s.x.row_len(), 0.0);
    }

    /// The prediction of the coming step from the state and `a`, `a_prev`.
    fn predict(&mut self, s: &State, forces: &ForceModel, dt: f64) {
        let chunk = forces.split.elems;
        let (x, v) = (s.x.flat(), s.v.flat());
        let (a, ap) = (self.a.flat(), self.a_prev.flat());
        zip2_mut(chunk, &mut self.x_next, &mut self.v_pred, |o, xn, vp| {
            for m in 0..xn.len() {
                let (xi, vi, ai, api) = (x[o + m], v[o + m], a[o + m], ap[o + m]);
                xn[m] = predict_x(xi, vi, ai, api, dt);
                vp[m] = predict_v(vi, ai, api, dt);
            }
        });
    }
}

impl Beeman {
    /// One step without spring dampers. The forces need only each row's own
    /// predicted velocity, so it is formed row by row in `rows` and never
    /// stored; the new acceleration goes, row by row, over `a(t-dt)` once
    /// that is read. Same arithmetic as [`Self::pass_with_dampers`].
    fn pass(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        dt: f64,
        row_power: &mut [[f64; 2]],
    ) {
        forces.prepare(&self.x_next);
        let mut scratch = forces.take_scratch();
        let f = &*forces;
        let (nx, len, rows) = (s.x.nx(), s.x.row_len(), f.split.rows);
        let block = rows * len;
        let x_new = &self.x_next;
        let a = self.a.flat();
        s.v.flat_mut()
            .par_chunks_mut(block)
            .zip(s.x.flat_mut().par_chunks_mut(block))
            .zip(self.a_prev.flat_mut().par_chunks_mut(block))
            .zip(row_power.par_chunks_mut(rows))
            .zip(scratch.par_chunks_mut(f.block_scratch_len()))
            .zip(self.rows.par_chunks_mut(2 * len))
            .enumerate()
            .for_each(|(b, (((((v, x_out), ap), power), ring), tmp))| {
                let j0 = b * rows;
                f.begin_block(j0, x_new, None, ring);
                let (vp_row, an_row) = tmp.split_at_mut(len);
                for (k, pw) in power.iter_mut().enumerate() {
                    let r = j0 + k;
                    let (lo, hi) = (k * len, (k + 1) * len);
                    let o = j0 * len + lo;
                    let a_r = &a[o..o + len];
                    let xn = &x_new.flat()[o..o + len];
                    let (v_r, ap_r, xo_r) = (&mut v[lo..hi], &mut ap[lo..hi], &mut x_out[lo..hi]);
                    for m in 0..len {
                        vp_row[m] = predict_v(v_r[m], a_r[m], ap_r[m], dt);
                    }
                    f.accel_row(
                        r,
                        x_new,
                        None,
                        split_row(vp_row, nx),
                        ring,
                        split_row_mut(an_row, nx),
                    );
                    for m in 0..len {
                        let an = an_row[m];
                        let vn = correct_v(v_r[m], an, a_r[m], ap_r[m], dt);
                        v_r[m] = vn;
                        xo_r[m] = predict_x(xn[m], vn, an, a_r[m], dt);
                        ap_r[m] = an;
                    }
                    *pw = f.row_power(r, split_row(v_r, nx));
                }
            });
        forces.put_scratch(scratch);
        // x <- x(t+dt); x_next <- the prediction for t+2dt.
        std::mem::swap(&mut s.x, &mut self.x_next);
        // a_prev's storage now holds a(t+dt): a <- it, a_prev <- the old a.
        std::mem::swap(&mut self.a, &mut self.a_prev);
    }

    /// [`Self::pass`] on a triangle mesh (one row of vertices): the
    /// springs gathered for every vertex first (in parallel), then the rest
    /// per span of [`MESH_SPAN`] vertices on any thread, the same
    /// arithmetic vertex by vertex; the power is summed per span and the
    /// spans added in order.
    fn pass_spans(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        dt: f64,
        row_power: &mut [[f64; 2]],
    ) {
        forces.prepare(&self.x_next);
        let mut scratch = forces.take_scratch();
        let f = &*forces;
        let n = s.x.nx();
        let x_new = &self.x_next;
        f.begin_block(0, x_new, None, &mut scratch);
        let gathered = &scratch[..];
        let xn = split_row(x_new.flat(), n);
        let a = split_row(self.a.flat(), n);
        self.span_power.resize(n.div_ceil(MESH_SPAN), [0.0; 2]);
        spans_mut(s.v.flat_mut(), n)
            .into_par_iter()
            .zip(spans_mut(s.x.flat_mut(), n))
            .zip(spans_mut(self.a_prev.flat_mut(), n))
            .zip(self.span_power.par_iter_mut())
            .zip(self.rows.par_chunks_mut(6 * MESH_SPAN))
            .enumerate()
            .for_each(|(k, ((((v, x_out), ap), power), tmp))| {
                let i0 = k * MESH_SPAN;
                let len = v[0].len();
                let (vp, an) = tmp[..6 * len].split_at_mut(3 * len);
                let (mut vp, mut an) = (split_row_mut(vp, len), split_row_mut(an, len));
                for c in 0..3 {
                    let a_c = &a[c][i0..i0 + len];
                    for m in 0..len {
                        vp[c][m] = predict_v(v[c][m], a_c[m], ap[c][m], dt);
                    }
                }
                let [vpx, vpy, vpz] = &mut vp;
                let [anx, any, anz] = &mut an;
                f.accel_span(i0, x_new, [vpx, vpy, vpz], gathered, [anx, any, anz]);
                for c in 0..3 {
                    let (a_c, xn_c) = (&a[c][i0..i0 + len], &xn[c][i0..i0 + len]);
                    for m in 0..len {
                        let a_new = an[c][m];
                        let vn = correct_v(v[c][m], a_new, a_c[m], ap[c][m], dt);
                        v[c][m] = vn;
                        x_out[c][m] = predict_x(xn_c[m], vn, a_new, a_c[m], dt);
                        ap[c][m] = a_new;
                    }
                }
                let [vx, vy, vz] = &v;
                *power = f.span_power(0, i0, [vx, vy, vz]);
            });
        row_power[0] = self
            .span_power
            .iter()
            .fold([0.0, 0.0], |t, p| [t[0] + p[0], t[1] + p[1]]);
        forces.put_scratch(scratch);
        // x <- x(t+dt); x_next <- the prediction for t+2dt.
        std::mem::swap(&mut s.x, &mut self.x_next);
        // a_prev's storage now holds a(t+dt): a <- it, a_prev <- the old a.
        std::mem::swap(&mut self.a, &mut self.a_prev);
    }

    /// One step of a small grid without wind ([`ForceModel::plain_grid`]):
    /// [`Self::pass`]'s arithmetic, each stage one loop over the grid.
    fn pass_grid(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        dt: f64,
        row_power: &mut [[f64; 2]],
    ) {
        let mut scratch = forces.take_scratch();
        let f = &*forces;
        let (v, a, ap) = (s.v.flat(), self.a.flat(), self.a_prev.flat());
        let vp = self.v_pred.flat_mut();
        for m in 0..vp.len() {
            vp[m] = predict_v(v[m], a[m], ap[m], dt);
        }
        let an = self.a_next.flat_mut();
        f.accel_grid(&self.x_next, self.v_pred.flat(), &mut scratch, an);
        let (v, x_out) = (s.v.flat_mut(), s.x.flat_mut());
        let (an, xn) = (self.a_next.flat(), self.x_next.flat());
        for m in 0..v.len() {
            let vn = correct_v(v[m], an[m], a[m], ap[m], dt);
            v[m] = vn;
            x_out[m] = predict_x(xn[m], vn, an[m], a[m], dt);
        }
        for (r, pw) in row_power.iter_mut().enumerate() {
            *pw = f.row_power(r, s.v.row(r));
        }
        forces.put_scratch(scratch);
        // x <- x(t+dt); x_next <- the prediction for t+2dt; a_prev <- a,
        // a <- a(t+dt) (a_next's storage is scratch again).
        std::mem::swap(&mut s.x, &mut self.x_next);
        std::mem::swap(&mut self.a_prev, &mut self.a);
        std::mem::swap(&mut self.a, &mut self.a_next);
    }

    /// One step with spring dampers (or the aerodynamic wind), which read the predicted velocities of
    /// neighbouring rows: those are stored (`v_pred`), and the pass writes
    /// the next step's into `v_pred_next`.
    fn pass_with_dampers(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        dt: f64,
        row_power: &mut [[f64; 2]],
    ) {
        forces.prepare_at(&self.x_next, &self.v_pred);
        let mut scratch = forces.take_scratch();
        let f = &*forces;
        let (nx, len, rows) = (s.x.nx(), s.x.row_len(), f.split.rows);
        let block = rows * len;
        let (x_new, v_pred) = (&self.x_next, &self.v_pred);
        let (a, ap) = (self.a.flat(), self.a_prev.flat());
        // Per block: a(t+dt) at the prediction, then per row: correct v,
        // predict the next step into the old position buffer and v_pred_next,
        // and sum the row's power.
        s.v.flat_mut()
            .par_chunks_mut(block)
            .zip(s.x.flat_mut().par_chunks_mut(block))
            .zip(self.v_pred_next.flat_mut().par_chunks_mut(block))
            .zip(self.a_next.flat_mut().par_chunks_mut(block))
            .zip(row_power.par_chunks_mut(rows))
            .zip(scratch.par_chunks_mut(f.block_scratch_len()))
            .enumerate()
            .for_each(|(b, (((((v, x_out), vp_out), an), power), ring))| {
                let j0 = b * rows;
                f.accel_block(j0, x_new, v_pred, ring, an);
                for (r, pw) in power.iter_mut().enumerate() {
                    let (lo, hi) = (r * len, (r + 1) * len);
                    let o = j0 * len + lo;
                    let xn = &x_new.flat()[o..o + len];
                    let (a_r, ap_r) = (&a[o..o + len], &ap[o..o + len]);
                    let (v_r, an_r) = (&mut v[lo..hi], &an[lo..hi]);
                    let (xo_r, vpo_r) = (&mut x_out[lo..hi], &mut vp_out[lo..hi]);
                    for m in 0..len {
                        let vn = correct_v(v_r[m], an_r[m], a_r[m], ap_r[m], dt);
                        v_r[m] = vn;
                        xo_r[m] = predict_x(xn[m], vn, an_r[m], a_r[m], dt);
                        vpo_r[m] = predict_v(vn, an_r[m], a_r[m], dt);
                    }
                    let [vx, vy, vz] = split_row(v_r, nx);
                    *pw = f.row_power(j0 + r, [vx, vy, vz]);
                }
            });
        forces.put_scratch(scratch);
        // x <- x(t+dt); x_next <- the prediction for t+2dt.
        std::mem::swap(&mut s.x, &mut self.x_next);
        std::mem::swap(&mut self.v_pred, &mut self.v_pred_next);
        // a_prev <- a, a <- a_next, a_next <- (old a_prev, now scratch).
        std::mem::swap(&mut self.a_prev, &mut self.a);
        std::mem::swap(&mut self.a, &mut self.a_next);
    }
}

/// `x + v dt + (2/3) a dt² - (1/6) a(t-dt) dt²`
#[inline]
fn predict_x(x: f64, v: f64, a: f64, a_prev: f64, dt: f64) -> f64 {
    x + (v * dt + (2.0 / 3.0 * a - 1.0 / 6.0 * a_prev) * (dt * dt))
}

/// `v + (3/2) a dt - (1/2) a(t-dt) dt`
#[inline]
fn predict_v(v: f64, a: f64, a_prev: f64, dt: f64) -> f64 {
    v + (1.5 * a - 0.5 * a_prev) * dt
}

/// `v + (5/12) a(t+dt) dt + (2/3) a dt - (1/12) a(t-dt) dt`
#[inline]
fn correct_v(v: f64, a_next: f64, a: f64, a_prev: f64, dt: f64) -> f64 {
    v + (5.0 / 12.0 * a_next + 2.0 / 3.0 * a - 1.0 / 12.0 * a_prev) * dt
}

impl Integrator for Beeman {
    fn method(&self) -> Method {
        Method::Beeman
    }

    fn reset(&mut self) {
        self.started = false;
    }

    /// `a(t)` and `a(t - dt)`; the prediction of the coming step is a
    /// function of them and the state, made again on loading.
    fn save_history(&self, w: &mut Writer) {
        w.bool(self.started);
        w.f64s(self.a.flat());
        w.f64s(self.a_prev.flat());
    }

    fn load_history(&mut self, r: &mut Reader, at: &Resume<'_>) -> Result<(), CheckpointError> {
        self.started = r.bool("Beeman: started")?;
        r.f64s_into(self.a.flat_mut(), "Beeman: a(t)")?;
        r.f64s_into(self.a_prev.flat_mut(), "Beeman: a(t - dt)")?;
        if self.started {
            self.size_rows(at.state, at.forces);
            self.predict(at.state, at.forces, at.dt);
        }
        Ok(())
    }

    /// Contact moved the particles `touched` after the step. Their
    /// accelerations `a(t)` and `a(t - dt)` are kept: they are the cloth's
    /// forces, which contact does not change (it acts as an impulse and a
    /// projection, outside the force model), and a reset would cost the
    /// Euler bootstrap's two extra force evaluations at every step in
    /// contact. What was predicted from the uncorrected state, the next
    /// positions and predicted velocities, is predicted again from the
    /// corrected one with the same formulas.
    fn after_contact(&mut self, s: &State, touched: &[usize], dt: f64) {
        if !self.started {
            return;
        }
        let (x, v, a, ap) = (s.x.flat(), s.v.flat(), self.a.flat(), self.a_prev.flat());
        for &p in touched {
            for c in 0..3 {
                let m = s.x.index(p, c);
                self.x_next.flat_mut()[m] = predict_x(x[m], v[m], a[m], ap[m], dt);
                self.v_pred.flat_mut()[m] = predict_v(v[m], a[m], ap[m], dt);
            }
        }
    }

    /// After a correction of the state (strain limit): `a(t-dt)` was
    /// evaluated at the previous step's state, which the correction did not
    /// touch, so it stays as history; `a(t)` was evaluated at the
    /// uncorrected positions, so it is evaluated again at the corrected
    /// state (one force evaluation), and the prediction made again.
    fn state_corrected(&mut self, s: &State, forces: &mut ForceModel, dt: f64) {
        if !self.started {
            return;
        }
        forces.accelerations(&s.x, &s.v, &mut self.a);
        self.predict(s, forces, dt);
    }

    fn step(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        dt: f64,
        row_power: &mut [[f64; 2]],
    ) -> bool {
        if !self.started {
            self.bootstrap(s, forces, dt);
        }
        if forces.plain_grid() {
            self.pass_grid(s, forces, dt, row_power);
        } else if forces.needs_all_velocities() {
            self.pass_with_dampers(s, forces, dt, row_power);
        } else if forces.edges.is_some() {
            self.pass_spans(s, forces, dt, row_power);
        } else {
            self.pass(s, forces, dt, row_power);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::forces::Handle;
    use crate::cloth::mesh::Mesh;
    use crate::cloth::par::Split;
    use crate::cloth::params::Params;
    use crate::cloth::spec::ClothSpec;

    fn bits(f: &Field3) -> Vec<u64> {
        f.flat().iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn the_whole_grid_pass_is_the_row_pass_to_the_bit() {
        // Drag and a drag handle on; two corners pinned.
        let mut spec = ClothSpec::example();
        (spec.grid.nx, spec.grid.ny) = (11, 7);
        let p = Params::from_spec(&spec).expect("a valid spec");
        let mesh = Mesh::new(&p);
        let mut forces = ForceModel::new(&p, &mesh, Split::new(mesh.nx, mesh.ny, 1));
        forces.handles.push(Handle {
            particle: 40,
            target: nalgebra::Vector3::new(0.3, 0.2, 0.4),
            k: 500.0,
            c: 2.0 * 500.0f64.sqrt(),
        });
        assert!(forces.plain_grid());
        let dt = 1e-3;
        let mut rows = State {
            x: mesh.x0.clone(),
            v: Field3::zeros(mesh.nx, mesh.ny),
        };
        let mut by_rows = Beeman::new(mesh.nx, mesh.ny);
        by_rows.bootstrap(&rows, &mut forces, dt);
        let (mut grid, mut whole) = (rows.clone(), by_rows.clone());
        let mut power = (vec![[0.0; 2]; mesh.ny], vec![[0.0; 2]; mesh.ny]);
        for _ in 0..200 {
            by_rows.pass(&mut rows, &mut forces, dt, &mut power.0);
            whole.pass_grid(&mut grid, &mut forces, dt, &mut power.1);
        }
        assert!(
            (rows.x.get(40) - mesh.x0.get(40)).norm() > 0.05,
            "the cloth moved"
        );
        assert_eq!(bits(&rows.x), bits(&grid.x));
        assert_eq!(bits(&rows.v), bits(&grid.v));
        assert_eq!(bits(&by_rows.a), bits(&whole.a));
        assert_eq!(bits(&by_rows.x_next), bits(&whole.x_next));
        assert_eq!(power.0, power.1);
    }

    #[test]
    fn a_mesh_by_spans_steps_as_in_one_row_to_the_bit() {
        // A 72 x 72 grid as a mesh: 5184 vertices, two spans; drag and a
        // drag handle in the second span; on two threads.
        let mut spec = ClothSpec::example();
        (spec.grid.nx, spec.grid.ny) = (72, 72);
        spec.damping = 0.02;
        let spec = crate::cloth::mesh::grid_as_mesh(&spec).expect("a valid grid");
        let p = Params::from_spec(&spec).expect("a valid spec");
        let mesh = Mesh::new(&p);
        assert_eq!((mesh.nx, mesh.ny), (5184, 1));
        let mut forces = ForceModel::new(&p, &mesh, Split::new(mesh.nx, mesh.ny, 2));
        forces.handles.push(Handle {
            particle: 5000,
            target: nalgebra::Vector3::new(0.3, 0.2, 0.4),
            k: 500.0,
            c: 2.0 * 500.0f64.sqrt(),
        });
        assert!(forces.edges.is_some() && !forces.needs_all_velocities());
        let dt = 1e-4;
        let mut one = State {
            x: mesh.x0.clone(),
            v: Field3::zeros(mesh.nx, mesh.ny),
        };
        let mut by_row = Beeman::new(mesh.nx, mesh.ny);
        by_row.bootstrap(&one, &mut forces, dt);
        let (mut spans, mut by_spans) = (one.clone(), by_row.clone());
        let mut power = ([[0.0; 2]; 1], [[0.0; 2]; 1]);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("a pool");
        pool.install(|| {
            for _ in 0..100 {
                by_row.pass(&mut one, &mut forces, dt, &mut power.0);
                by_spans.pass_spans(&mut spans, &mut forces, dt, &mut power.1);
            }
        });
        assert!(
            (one.x.get(5000) - mesh.x0.get(5000)).norm() > 1e-3,
            "the handle moved its vertex"
        );
        assert_eq!(bits(&one.x), bits(&spans.x));
        assert_eq!(bits(&one.v), bits(&spans.v));
        assert_eq!(bits(&by_row.a), bits(&by_spans.a));
        assert_eq!(bits(&by_row.x_next), bits(&by_spans.x_next));
        // The power is summed in another order: equal to rounding.
        let (a, b) = (power.0[0][0], power.1[0][0]);
        assert!(a > 0.0 && (a - b).abs() <= 1e-13 * a, "{a} vs {b}");
    }
}
