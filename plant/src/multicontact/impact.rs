//! Rigid impacts onto a contact set, and the rule that chooses the post-impact set.
//!
//! **Impact onto a set.** In the floating-base coordinates `x = (y, z, q1..q6)` the velocity jumps to
//! `xd+ = xd- - M_e^-1 J^T (J M_e^-1 J^T)^-1 J xd-`: the projection that zeroes the velocities of the
//! set's points (and the knee rate if locked) and keeps every momentum orthogonal to the constraints;
//! the impulses on the robot are `Lambda = -(J M_e^-1 J^T)^-1 J xd-`. The rows are those of
//! [`super::domain::constraint_rows`]: for a flat foot the heel's tangential row is left out (it is the
//! toe's, rank 3), and where rows are still dependent (a singular pose) the Schur complement is
//! pseudo-inverted by an SVD (`rank_deficient` is then set). Kinetic energy cannot rise: `xd+` is the
//! `M_e`-orthogonal projection of `xd-` onto the constraint space.
//!
//! **The post-impact set** ([`select_impact`]). Given the points in contact before (`before`) and the
//! points that strike (`impacting`), the candidates are `impacting` plus any subset of the points of
//! `before` not striking. A candidate qualifies if every normal impulse of its points is compressive
//! (`>= -1e-12 m g` N s) and every released point (in `before`, not in the candidate) separates: its
//! normal velocity after the impact is `>= -1e-9` m/s. The chosen set is the **largest** qualifying one
//! (most points), and among equally large ones the one with the lowest code ([`ContactSet`]`.0`); the
//! selection reports how many qualified, and `None` if none did. The paper's case, the rear foot
//! leaving at the collision, is what the rule gives whenever keeping the rear foot would need a
//! pulling impulse on it; otherwise it keeps the rear foot and double support begins.

use nalgebra::{DVector, SVector};

use super::domain::{constraint_rows, ContactForces, ContactPoint, ContactSet, Vec8};
use super::kkt::solve_kkt;
use super::points::{angles, point_kin_t, NX};
use crate::dynamics::Model;
use crate::impact::floating_mass_matrix;
use crate::kinematics::Trig;

/// The result of a rigid impact onto a set.
#[derive(Clone, Debug)]
pub struct ImpactResult {
    /// The set the velocities were projected onto.
    pub set: ContactSet,
    /// Post-impact floating-base velocities `(yd, zd, qd1..qd6)`.
    pub xd: [f64; NX],
    /// The impulses on the robot, N s (`cop`: centre of the normal impulses of each foot from its heel;
    /// `knee`: the knee-lock impulse, N m s).
    pub impulse: ContactForces,
    /// `(tangential, normal)` velocity of each point after the impact (index `ContactPoint as usize`).
    pub velocity_after: [[f64; 2]; 4],
    /// Kinetic energy before and after, J.
    pub kinetic_before: f64,
    pub kinetic_after: f64,
    /// `true` if the constraint rows were dependent (pseudo-inverse used).
    pub rank_deficient: bool,
}

/// Rigid impact of the state `(x, xd-)` onto `set` (plus the knee lock if `knee_locked`). `None` if the
/// mass matrix is not positive definite or a value is not finite.
pub fn impact(
    model: &Model,
    x: &[f64; NX],
    xd: &[f64; NX],
    set: ContactSet,
    knee_locked: bool,
) -> Option<ImpactResult> {
    let q = angles(x);
    let t = Trig::from_q(&q);
    let me = floating_mass_matrix(model, &q);
    let rows = constraint_rows(model, &t, x, xd, set, knee_locked);
    let v = DVector::from_column_slice(xd);
    let c = -(&rows.jac * &v);
    let (dv, lam, deficient) = solve_kkt(&me, &rows.jac, &Vec8::zeros(), &c)?;
    let xm = SVector::<f64, NX>::from_column_slice(xd);
    let xp = xm + dv;
    let ke = |u: &SVector<f64, NX>| 0.5 * (u.transpose() * me * u)[(0, 0)];
    let p = &model.params;
    let xdp: [f64; NX] = std::array::from_fn(|i| xp[i]);
    let mut velocity_after = [[0.0; 2]; 4];
    for cp in ContactPoint::ALL {
        velocity_after[cp as usize] = point_kin_t(p, &t, x, &xdp, cp).vel;
    }
    Some(ImpactResult {
        set,
        xd: xdp,
        impulse: ContactForces::from_multipliers(&rows, &lam, set, [p.l[0], p.l[5]]),
        velocity_after,
        kinetic_before: ke(&xm),
        kinetic_after: ke(&xp),
        rank_deficient: deficient,
    })
}

/// One candidate post-impact set of [`select_impact`].
#[derive(Clone, Debug)]
pub struct Candidate {
    /// The candidate set.
    pub set: ContactSet,
    /// Its impact (`None` if it could not be computed).
    pub result: Option<ImpactResult>,
    /// The smallest normal impulse over its points, N s (`+inf` if none).
    pub min_normal_impulse: f64,
    /// The smallest normal velocity after the impact over the released points, m/s (`+inf` if none).
    pub min_release_velocity: f64,
    /// Compressive impulses and separating released points.
    pub qualifies: bool,
}

/// The candidates and the chosen post-impact set.
#[derive(Clone, Debug)]
pub struct Selection {
    /// Every candidate, by increasing code.
    pub candidates: Vec<Candidate>,
    /// Index into `candidates` of the chosen one, `None` if none qualified.
    pub chosen: Option<usize>,
    /// How many candidates qualified (more than one: the rule picked the largest).
    pub qualifying: usize,
}

impl Selection {
    /// The chosen candidate.
    pub fn chosen(&self) -> Option<&Candidate> {
        self.chosen.map(|i| &self.candidates[i])
    }
}

/// The post-impact set by the rule of the module documentation: `before` the points in contact before
/// the impact, `impacting` the points that strike the ground.
pub fn select_impact(
    model: &Model,
    x: &[f64; NX],
    xd: &[f64; NX],
    before: ContactSet,
    impacting: ContactSet,
    knee_locked: bool,
) -> Selection {
    let w = model.mtot * model.params.g0;
    let keepable = ContactSet(before.0 & !impacting.0 & 0xf);
    let mut candidates = Vec::new();
    for s in 0u8..16 {
        if s & !keepable.0 != 0 {
            continue;
        }
        let set = impacting.union(ContactSet(s));
        let result = impact(model, x, xd, set, knee_locked);
        let (mut min_n, mut min_v) = (f64::INFINITY, f64::INFINITY);
        if let Some(r) = &result {
            for cp in set.points() {
                min_n = min_n.min(r.impulse.point[cp as usize][1]);
            }
            for cp in before.points().into_iter().filter(|&cp| !set.contains(cp)) {
                min_v = min_v.min(r.velocity_after[cp as usize][1]);
            }
        }
        let qualifies = result.is_some() && min_n >= -1e-12 * w && min_v >= -1e-9;
        candidates.push(Candidate { set, result, min_normal_impulse: min_n, min_release_velocity: min_v, qualifies });
    }
    candidates.sort_by_key(|c| c.set.0);
    let qualifying = candidates.iter().filter(|c| c.qualifies).count();
    let mut chosen: Option<usize> = None;
    for (i, c) in candidates.iter().enumerate() {
        let larger = match chosen {
            None => true,
            Some(j) => c.set.len() > candidates[j].set.len(),
        };
        if c.qualifies && larger {
            chosen = Some(i);
        }
    }
    Selection { candidates, chosen, qualifying }
}
