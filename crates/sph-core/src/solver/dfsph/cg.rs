//! DFSPH's pressure solve by conjugate gradients: the matrix-free operator, its Jacobi
//! preconditioner and the solve that hands its result to the projected iterations.

use rayon::prelude::*;

use super::{Dfsph, Solve, Step, error_of};
use crate::error::{Result, SphError};
use crate::math::{Real, Vector};

/// `s D(G(k))` on the particles of `active`, the others held at `k = 0`.
struct PressureOperator<'s, 'a> {
    step: &'s Step<'a>,
    active: &'s [u32],
    scale: Real,
}

impl std::fmt::Debug for PressureOperator<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PressureOperator({} unknowns)", self.active.len())
    }
}

impl PressureOperator<'_, '_> {
    fn apply_to(&self, x: &[Real]) -> Vec<Real> {
        let n = self.step.x.len();
        let mut k = vec![0.0; n];
        for (a, &i) in self.active.iter().enumerate() {
            k[i as usize] = x[a];
        }
        // The correction a unit step would make, then its divergence on the active set.
        let g: Vec<Vector> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|i| self.step.pressure_gradient(i, &k))
            .collect();
        self.active
            .par_iter()
            .with_min_len(256)
            .map(|&i| self.scale * self.step.compression_rate(i as usize, &g))
            .collect()
    }
}

impl faer::matrix_free::LinOp<f64> for PressureOperator<'_, '_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: faer::Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }

    fn nrows(&self) -> usize {
        self.active.len()
    }

    fn ncols(&self) -> usize {
        self.active.len()
    }

    fn apply(
        &self,
        mut out: faer::MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        _par: faer::Par,
        _stack: &mut faer::dyn_stack::MemStack,
    ) {
        for c in 0..rhs.ncols() {
            let x: Vec<Real> = (0..rhs.nrows()).map(|r| rhs[(r, c)]).collect();
            for (r, y) in self.apply_to(&x).into_iter().enumerate() {
                out[(r, c)] = y;
            }
        }
    }

    fn conj_apply(
        &self,
        out: faer::MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        par: faer::Par,
        stack: &mut faer::dyn_stack::MemStack,
    ) {
        // A real operator is its own conjugate.
        self.apply(out, rhs, par, stack);
    }
}

/// The inverse of the operator's diagonal, `factor_i / s`.
#[derive(Debug)]
struct DiagonalPreconditioner {
    inverse: Vec<Real>,
}

impl faer::matrix_free::LinOp<f64> for DiagonalPreconditioner {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: faer::Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }

    fn nrows(&self) -> usize {
        self.inverse.len()
    }

    fn ncols(&self) -> usize {
        self.inverse.len()
    }

    fn apply(
        &self,
        mut out: faer::MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        _par: faer::Par,
        _stack: &mut faer::dyn_stack::MemStack,
    ) {
        for c in 0..rhs.ncols() {
            for r in 0..rhs.nrows() {
                out[(r, c)] = rhs[(r, c)] * self.inverse[r];
            }
        }
    }

    fn conj_apply(
        &self,
        out: faer::MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        par: faer::Par,
        stack: &mut faer::dyn_stack::MemStack,
    ) {
        self.apply(out, rhs, par, stack);
    }
}

impl faer::matrix_free::Precond<f64> for DiagonalPreconditioner {}

impl Dfsph {
    /// Solves the pressure system of `which` by conjugate gradients from the warm start in
    /// `self.total`, leaving the solution, clamped at zero, in `self.total` (uncorrected
    /// `v`); returns iterations.
    pub(super) fn conjugate_gradient(
        &mut self,
        step: &Step<'_>,
        v: &[Vector],
        which: Solve,
        tolerance: Real,
        step_index: u64,
    ) -> Result<usize> {
        use faer::matrix_free::conjugate_gradient::{
            CgError, CgParams, conjugate_gradient, conjugate_gradient_scratch,
        };
        let n = v.len();
        let scale = match which {
            Solve::Divergence => step.dt,
            Solve::Density => step.dt * step.dt,
        };
        let errors: Vec<Real> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|i| error_of(step, v, which, i).unwrap_or(0.0).max(0.0))
            .collect();
        let active: Vec<u32> = (0..n as u32)
            .filter(|&i| errors[i as usize] > 0.0 && self.factor[i as usize] > 0.0)
            .collect();
        let m = active.len();
        if m == 0 {
            self.total.iter_mut().for_each(|k| *k = 0.0);
            return Ok(0);
        }
        let op = PressureOperator {
            step,
            active: &active,
            scale,
        };
        let precond = DiagonalPreconditioner {
            inverse: active.iter().map(|&i| self.factor[i as usize] / scale).collect(),
        };
        let b = faer::Mat::from_fn(m, 1, |r, _| errors[active[r] as usize]);
        let mut x = faer::Mat::from_fn(m, 1, |r, _| self.total[active[r] as usize]);
        // The solve's residual is in the error's units; a root-mean-square error at the
        // tolerance bounds the mean error the Jacobi solve measures.
        let target = match which {
            Solve::Divergence => tolerance * step.rho0 / step.dt,
            Solve::Density => tolerance * step.rho0,
        };
        let params = CgParams {
            abs_tolerance: target * (n as Real).sqrt(),
            rel_tolerance: 0.0,
            max_iters: self.params.max_iterations,
            ..CgParams::default()
        };
        let mut mem =
            faer::dyn_stack::MemBuffer::new(conjugate_gradient_scratch(&precond, &op, 1, faer::Par::Seq));
        let info = conjugate_gradient(
            x.as_mut(),
            &precond,
            &op,
            b.as_ref(),
            params,
            |_| {},
            faer::Par::Seq,
            faer::dyn_stack::MemStack::new(&mut mem),
        );
        let iterations = match info {
            Ok(info) => info.iter_count,
            Err(CgError::NoConvergence { abs_residual, .. }) => {
                return Err(SphError::NotConverged {
                    step: step_index,
                    solve: match which {
                        Solve::Divergence => "divergence-free (conjugate gradient)",
                        Solve::Density => "constant-density (conjugate gradient)",
                    },
                    iterations: self.params.max_iterations,
                    residual: abs_residual / (n as Real).sqrt() / target * tolerance,
                });
            }
            // Rounding can make a semi-definite operator look indefinite: keep the iterate
            // and let the Jacobi iterations finish the solve.
            Err(_) => 0,
        };
        // The linear solve knows no `k >= 0`; the projected iterations after it do.
        self.total.iter_mut().for_each(|k| *k = 0.0);
        for (r, &i) in active.iter().enumerate() {
            self.total[i as usize] = x[(r, 0)].max(0.0);
        }
        Ok(iterations)
    }
}
