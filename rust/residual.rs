//! The Isaacs residual of the value V (docs/theory: The Isaacs residual).
//!
//! Where V is differentiable and is the value of the game (the attacker minimising the
//! terminal distance, no running cost), it satisfies
//! `H = grad_xA V . vA + grad_xD V . vD - mu (vA . grad_vA V + vD . grad_vD V)
//!      - uA |grad_vA V| + uD |grad_vD V| = 0`.
//! The exact solver evaluates V at any state, so the gradient is taken by central
//! differences at two steps, `h` and `h / 2`, in each of the eight coordinates
//! `(xA, yA, vxA, vyA, xD, yD, vxD, vyD)`. The two estimates of H bound the truncation
//! error (their difference, which the Richardson argument makes an over-estimate for a
//! smooth V once h is small); a winner change among the perturbed states, or gradient
//! components that disagree between the two steps, or one-sided slopes that disagree,
//! mean that V jumps or has a kink within the steps: the residual then reports that
//! instead of a number.

use crate::error::{CoreError, Stop};
use crate::kinematics::Vec2;
use crate::solve::{per_row, solve, state_row, Winner};
use crate::tangency::GameState;

/// Default step of the central differences (the second step is half of it), relative to
/// the game's length scale `1 + |xA - target| + |xD - target|`.
pub const RESIDUAL_STEP: f64 = 1e-4;
/// Gradient components of the two steps that differ by more than this, relative to
/// `1 + |component|`, mean V is not differentiable there.
pub const JUMP_TOLERANCE: f64 = 1e-3;
/// One-sided slopes at the smaller step that differ by more than this, relative to
/// `1 + |slope|`, mean V has a kink there.
pub const KINK_TOLERANCE: f64 = 5e-2;
/// Relative accuracy of one value of the solver (its terminal points are refined to the
/// rounding of the length scale): the rounding term of the error bound.
const VALUE_ACCURACY: f64 = 1e-12;

/// What the residual found at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Residual {
    /// The attacker wins at the state: V is not a defender's distance there.
    AttackerWins,
    /// V jumps or kinks within the steps (a winner change, or differences that disagree).
    Jump,
    /// `H` at the smaller step, an estimate of its error, and the gradient of V.
    Value {
        h: f64,
        bound: f64,
        gradient: [f64; 8],
    },
}

impl Residual {
    /// The verdicts' names, indexed by [`Residual::code`].
    pub const NAMES: [&'static str; 5] = ["zero", "negative", "positive", "jump", "attacker_wins"];

    /// The verdict: zero within its bound, negative (the attacker can lower V whatever
    /// the defender does), positive (the defender can raise it), a jump, or an attacker
    /// win.
    pub fn code(&self) -> u8 {
        match self {
            Residual::Value { h, bound, .. } if h.abs() <= *bound => 0,
            Residual::Value { h, .. } if *h < 0.0 => 1,
            Residual::Value { .. } => 2,
            Residual::Jump => 3,
            Residual::AttackerWins => 4,
        }
    }

    /// The verdict's name.
    pub fn name(&self) -> &'static str {
        Self::NAMES[self.code() as usize]
    }
}

fn game_of(z: &[f64; 8], like: &GameState) -> GameState {
    state_row(z, like.attacker.max_accel, like.defender.max_accel, like.mu)
}

/// `H` of the gradient `g` at the state `z`.
fn hamiltonian(g: &[f64; 8], z: &[f64; 8], game: &GameState) -> f64 {
    let (ua, ud, mu) = (game.attacker.max_accel, game.defender.max_accel, game.mu);
    let dot = |i: usize, j: usize| g[i] * z[j] + g[i + 1] * z[j + 1];
    let norm = |i: usize| g[i].hypot(g[i + 1]);
    dot(0, 2) + dot(4, 6) - mu * (dot(2, 2) + dot(6, 6)) - ua * norm(2) + ud * norm(6)
}

/// The Isaacs residual of V at one state, with central differences at `step` and
/// `step / 2` (relative to the length scale).
pub fn isaacs_residual(game: GameState, target: Vec2, include_r_iii: bool, step: f64) -> Residual {
    let v0 = solve(game, target, include_r_iii);
    if v0.winner == Winner::Attacker {
        return Residual::AttackerWins;
    }
    let z = game.row();
    let scale =
        1.0 + (game.attacker.position - target).norm() + (game.defender.position - target).norm();
    let value = |dz: (usize, f64)| -> Option<f64> {
        let mut w = z;
        w[dz.0] += dz.1;
        let s = solve(game_of(&w, &game), target, include_r_iii);
        (s.winner == Winner::Defender).then_some(s.value)
    };
    let mut grads = [[0.0; 8]; 2];
    let h0 = step * scale;
    #[allow(clippy::needless_range_loop)] // k is the coordinate perturbed as well
    for k in 0..8 {
        for (m, h) in [h0, 0.5 * h0].into_iter().enumerate() {
            let (Some(up), Some(down)) = (value((k, h)), value((k, -h))) else {
                return Residual::Jump; // the winner changes within the step
            };
            grads[m][k] = (up - down) / (2.0 * h);
            if m == 1 {
                let (fwd, bwd) = ((up - v0.value) / h, (v0.value - down) / h);
                if (fwd - bwd).abs() > KINK_TOLERANCE * (1.0 + fwd.abs().max(bwd.abs())) {
                    return Residual::Jump;
                }
            }
        }
        let (a, b) = (grads[0][k], grads[1][k]);
        if !((a - b).abs() <= JUMP_TOLERANCE * (1.0 + a.abs().max(b.abs()))) {
            return Residual::Jump;
        }
    }
    let (h_coarse, h_fine) = (
        hamiltonian(&grads[0], &z, &game),
        hamiltonian(&grads[1], &z, &game),
    );
    if !(h_fine.is_finite() && h_coarse.is_finite()) {
        return Residual::Jump; // no number: never reported as a sign
    }
    // the rounding of the values, through the differences and H's coefficients
    let speeds = z[2].hypot(z[3]) + z[6].hypot(z[7]);
    let coefficients =
        1.0 + speeds * (1.0 + game.mu) + game.attacker.max_accel + game.defender.max_accel;
    let rounding = 8.0 * VALUE_ACCURACY * scale / (0.5 * h0) * coefficients;
    Residual::Value {
        h: h_fine,
        bound: (h_fine - h_coarse).abs() + rounding,
        gradient: grads[1],
    }
}

/// [`isaacs_residual`] of many states `(xA, yA, vxA, vyA, xD, yD, vxD, vyD)` (flat, 8 per
/// row) in parallel. Stops with [`CoreError::Interrupted`] once `stop` is requested.
#[allow(clippy::too_many_arguments)]
pub fn isaacs_residual_many(
    states: &[f64],
    ua: f64,
    ud: f64,
    mu: f64,
    target: Vec2,
    include_r_iii: bool,
    step: f64,
    out: &mut [Residual],
    stop: &Stop,
) -> Result<(), CoreError> {
    per_row(states, ua, ud, mu, out, stop, |game| {
        isaacs_residual(game, target, include_r_iii, step)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Player;

    #[test]
    fn hamiltonian_of_a_known_gradient() {
        // g = (1, 0 | 0, 2 | 0, 0 | 3, 4) at vA = (0.5, 0), vD = (0, 1), mu = 0.5:
        // 0.5 + 0 - 0.5 (0 + 4) - 1 * 2 + 2 * 5 = 6.5
        let game = GameState {
            attacker: Player::new([0.0, 0.0], [0.5, 0.0], 1.0),
            defender: Player::new([1.0, 0.0], [0.0, 1.0], 2.0),
            mu: 0.5,
        };
        let g = [1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 3.0, 4.0];
        assert!((hamiltonian(&g, &game.row(), &game) - 6.5).abs() < 1e-15);
    }

    #[test]
    fn attacker_wins_and_the_paper_case_1() {
        let win = GameState {
            attacker: Player::new([0.05, 0.0], [0.0, 0.0], 1.0),
            defender: Player::new([3.0, 3.0], [0.0, 0.0], 2.0),
            mu: 1.0,
        };
        assert_eq!(
            isaacs_residual(win, Vec2::zeros(), true, RESIDUAL_STEP),
            Residual::AttackerWins
        );
        let case1 = GameState {
            attacker: Player::new([1.0, -0.1], [0.0, 0.0], 1.0),
            defender: Player::new([1.2, 0.1], [-0.5, -1.0], 2.0),
            mu: 1.0,
        };
        let r = isaacs_residual(case1, Vec2::zeros(), true, RESIDUAL_STEP);
        assert!(
            matches!(r, Residual::Value { .. } | Residual::Jump),
            "{r:?}"
        );
    }
}
