//! Named gaits: a gait is the plant and controller parameters it was designed with plus its fixed point, stored in `controller/resources/gaits/NAME.json`.
//!
//! A gait file (JSON) holds, by FMU variable name, the plant start values (`plant`, e.g. the ankle
//! spring `K0`, `KM`) and the controller's (`controller`, e.g. `theta4d`, `Kp_hip`) that differ
//! from the FMUs' defaults, the slope it was designed on, and its fixed point just after an
//! exchange of the feet: what `--gait NAME` sets before the user's own `--set` values. Its
//! `design` object records what the design search measured (period, eigenvalues, margins) and how
//! to regenerate it; it is informative only. The files are compiled in ([`builtin`]).

use serde::{Deserialize, Serialize};

use crate::params::ControllerParams;
use crate::ResourceError;
use plant::params::Params;

/// A gait: parameters by FMU variable name and its fixed point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gait {
    /// Its name (`--gait NAME`).
    pub name: String,
    /// One paragraph: what the gait is and where it comes from.
    pub description: String,
    /// The slope it was designed on, rad (the plant's and the controller's `phi` and `phi0`).
    pub slope: f64,
    /// Plant start values, in order.
    pub plant: Vec<(String, f64)>,
    /// Controller start values, in order.
    pub controller: Vec<(String, f64)>,
    /// The hybrid controller's settings for this gait, by controller FMU name ([`supervisor_names`]:
    /// `C`, `C_out`, `reference`, `qp`, the allocation's limits), in order; the others keep
    /// [`crate::hybrid::HybridParams::default`]'s (the paper's rules).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hybrid: Vec<(String, f64)>,
    /// `[q; qd]` just after an exchange of the feet, on `slope`.
    pub fixed_point: [f64; 12],
    /// What the design measured (informative).
    #[serde(default)]
    pub design: serde_json::Value,
}

/// The compiled-in gait files: (name, text).
const FILES: [(&str, &str); 4] = [
    ("lean-back", include_str!("../resources/gaits/lean-back.json")),
    ("probe", include_str!("../resources/gaits/probe.json")),
    ("upright", include_str!("../resources/gaits/upright.json")),
    ("upright-continuous", include_str!("../resources/gaits/upright-continuous.json")),
];

/// The default gait's name (of the command line and the analyses; the FMUs' own parameter
/// defaults are `lean-back`'s controller).
pub const DEFAULT_GAIT: &str = "upright";

/// The names of the compiled-in gaits.
pub fn names() -> Vec<&'static str> {
    FILES.iter().map(|f| f.0).collect()
}

/// The compiled-in gait `name`.
pub fn builtin(name: &str) -> Result<Gait, ResourceError> {
    let text = FILES
        .iter()
        .find(|f| f.0 == name)
        .map(|f| f.1)
        .ok_or_else(|| ResourceError(format!("no gait named {name:?} (the gaits: {})", names().join(", "))))?;
    let g = Gait::from_json(text)?;
    if g.name != name {
        return Err(ResourceError(format!("gait file {name}.json names itself {:?}", g.name)));
    }
    Ok(g)
}

impl Gait {
    /// Parses and checks a gait file: every name known to [`set_plant`] / [`set_controller`], the
    /// parameters valid, the fixed point finite.
    pub fn from_json(text: &str) -> Result<Gait, ResourceError> {
        let g: Gait = serde_json::from_str(text).map_err(|e| ResourceError(format!("gait file: {e}")))?;
        if !g.fixed_point.iter().all(|v| v.is_finite()) {
            return Err(ResourceError(format!("gait {}: fixed point not finite", g.name)));
        }
        g.plant_params()?;
        g.controller_params()?;
        Ok(g)
    }

    /// The plant's parameters: [`Params::walking_preset`] with this gait's values on its slope.
    pub fn plant_params(&self) -> Result<Params, ResourceError> {
        let mut p = Params { phi: self.slope, ..Params::walking_preset() };
        for (n, v) in &self.plant {
            set_plant(&mut p, n, *v).map_err(|e| ResourceError(format!("gait {}: plant {n}: {e}", self.name)))?;
        }
        p.validate().map_err(|e| ResourceError(format!("gait {}: plant {}: {}", self.name, e.name, e.message)))?;
        Ok(p)
    }

    /// The controller's parameters: the defaults with this gait's values, its slope as `phi` and
    /// `phi0`, and the plant's spring in the model copy.
    pub fn controller_params(&self) -> Result<ControllerParams, ResourceError> {
        let plant = self.plant_params()?;
        let mut c = ControllerParams { phi: self.slope, phi0: self.slope, model: plant, ..ControllerParams::default() };
        for (n, v) in &self.controller {
            set_controller(&mut c, n, *v)
                .map_err(|e| ResourceError(format!("gait {}: controller {n}: {e}", self.name)))?;
        }
        c.validate().map_err(|e| ResourceError(format!("gait {}: controller {}: {}", self.name, e.name, e.message)))?;
        Ok(c)
    }

    /// The hybrid controller's settings: the defaults with this gait's [`Gait::hybrid`] values.
    pub fn hybrid_params(&self) -> Result<crate::hybrid::HybridParams, ResourceError> {
        let mut h = crate::hybrid::HybridParams::default();
        for (n, v) in &self.hybrid {
            set_supervisor(&mut h, n, *v).map_err(|e| ResourceError(format!("gait {}: hybrid {n}: {e}", self.name)))?;
        }
        Ok(h)
    }

    /// The plant start values of this gait (its values and its slope `phi`).
    pub fn plant_start(&self) -> Vec<(String, f64)> {
        let mut v = self.plant.clone();
        v.push(("phi".into(), self.slope));
        v
    }

    /// The controller start values of this gait (its values, its hybrid controller's settings, its
    /// slope as `phi` and `phi0`, and the plant's spring `K0`, `KM` for the model copy).
    pub fn controller_start(&self) -> Vec<(String, f64)> {
        let mut v: Vec<(String, f64)> = self.plant.iter().filter(|(n, _)| n == "K0" || n == "KM").cloned().collect();
        v.extend(self.controller.iter().cloned());
        v.extend(self.hybrid.iter().cloned());
        v.push(("phi".into(), self.slope));
        v.push(("phi0".into(), self.slope));
        v
    }
}

/// Sets the plant parameter `name`, by the plant FMU's variable name: Table 1 (`m[i]`, `l[i]`,
/// `c[i]`, `I[i]`, `i` = 1..6), `K0`, `KM`, `phi`, `g0`, `mu`, `fall_height`, `landing_tol` (the
/// parameters of `plant::Params`; the initial state `q0[i]`, `qd0[i]` and `tol` are not).
pub fn set_plant(p: &mut Params, name: &str, v: f64) -> Result<(), String> {
    *plant_field(p, name)? = v;
    Ok(())
}

/// The plant parameter `name` (one of those [`set_plant`] takes).
pub fn get_plant(p: &Params, name: &str) -> Result<f64, String> {
    let mut p = p.clone();
    Ok(*plant_field(&mut p, name)?)
}

/// The plant parameters [`set_plant`] takes, by name.
pub fn plant_names() -> Vec<String> {
    let mut v: Vec<String> =
        ["m", "l", "c", "I"].iter().flat_map(|n| (1..=6).map(move |i| format!("{n}[{i}]"))).collect();
    v.extend(["K0", "KM", "phi", "g0", "mu", "fall_height", "landing_tol"].map(String::from));
    v
}

/// `name` as `base[i]` with `i` in 1..=6: (`base`, the 0-based index).
fn indexed(name: &str) -> Option<(&str, usize)> {
    let (base, rest) = name.split_once('[')?;
    let i: usize = rest.strip_suffix(']')?.parse().ok()?;
    (1..=6).contains(&i).then_some((base, i - 1))
}

/// The Table 1 entry `name` (`m[i]`, `l[i]`, `c[i]`, `I[i]`) of `p`.
fn table1_field<'a>(p: &'a mut Params, name: &str) -> Option<&'a mut f64> {
    let (base, i) = indexed(name)?;
    Some(match base {
        "m" => &mut p.m[i],
        "l" => &mut p.l[i],
        "c" => &mut p.c[i],
        "I" => &mut p.inertia[i],
        _ => return None,
    })
}

fn plant_field<'a>(p: &'a mut Params, name: &str) -> Result<&'a mut f64, String> {
    let unknown = || {
        format!(
            "not a plant parameter (m[i], l[i], c[i], I[i], K0, KM, phi, g0, mu, fall_height, landing_tol): {name:?}"
        )
    };
    if indexed(name).is_some() {
        return table1_field(p, name).ok_or_else(unknown);
    }
    Ok(match name {
        "K0" => &mut p.k0,
        "KM" => &mut p.km,
        "phi" => &mut p.phi,
        "g0" => &mut p.g0,
        "mu" => &mut p.mu,
        "fall_height" => &mut p.fall_height,
        "landing_tol" => &mut p.landing_tol,
        _ => return Err(unknown()),
    })
}

/// The controller parameters of eq 15 a gait may carry (the controller FMU's variable names); the
/// swing-leg loops' [`crate::swing::PARAMETERS`] are the others.
pub const PD_NAMES: [&str; 6] = ["Kp4", "Kd4", "Kp6", "Kd6", "theta4d", "theta6d"];

/// The parameters a gait may carry for other slopes: the gravity compensation's toe term gain
/// ([`crate::gravity_comp::toe_compensation`]) and the set points' schedule
/// ([`crate::slope_schedule::PARAMETERS`]).
pub const SLOPE_NAMES: [&str; 3] = ["gc_toe", "theta4d_slope", "hip_b_slope"];

/// Every controller parameter a gait may carry.
pub fn controller_names() -> Vec<&'static str> {
    PD_NAMES.iter().copied().chain(crate::swing::PARAMETERS.iter().map(|p| p.0)).chain(SLOPE_NAMES).collect()
}

/// Every controller parameter [`set_controller`] takes: [`controller_names`], the slopes `phi`
/// and `phi0`, and the model copy's `m[i]`, `l[i]`, `c[i]`, `I[i]`, `g0`, `K0`, `KM` (the controller
/// FMU's variable names).
pub fn all_controller_names() -> Vec<String> {
    let mut v: Vec<String> = controller_names().into_iter().map(String::from).collect();
    v.extend(["phi", "phi0"].map(String::from));
    v.extend(plant_names().into_iter().filter(|n| indexed(n).is_some() || ["g0", "K0", "KM"].contains(&n.as_str())));
    v
}

/// Sets the controller parameter `name` (one of [`all_controller_names`]).
pub fn set_controller(c: &mut ControllerParams, name: &str, v: f64) -> Result<(), String> {
    *controller_field(c, name)? = v;
    Ok(())
}

/// The controller parameter `name` (one of [`all_controller_names`]).
pub fn get_controller(c: &ControllerParams, name: &str) -> Result<f64, String> {
    let mut c = c.clone();
    Ok(*controller_field(&mut c, name)?)
}

fn controller_field<'a>(c: &'a mut ControllerParams, name: &str) -> Result<&'a mut f64, String> {
    if let Some(i) = crate::swing::PARAMETERS.iter().position(|p| p.0 == name) {
        return Ok(c.swing.value_mut(i));
    }
    if let Some(i) = crate::slope_schedule::PARAMETERS.iter().position(|p| p.0 == name) {
        return Ok(c.slope_schedule.value_mut(i));
    }
    Ok(match name {
        "Kp4" => &mut c.kp4,
        "Kd4" => &mut c.kd4,
        "Kp6" => &mut c.kp6,
        "Kd6" => &mut c.kd6,
        "theta4d" => &mut c.torso_setpoint,
        "theta6d" => &mut c.theta6_setpoint,
        "phi" => &mut c.phi,
        "phi0" => &mut c.phi0,
        "gc_toe" => &mut c.gc_toe,
        "g0" => &mut c.model.g0,
        "K0" => &mut c.model.k0,
        "KM" => &mut c.model.km,
        _ => match table1_field(&mut c.model, name) {
            Some(f) => f,
            None => {
                return Err(format!("not a controller parameter ({}): {name:?}", all_controller_names().join(", ")))
            }
        },
    })
}

/// The hybrid controller's own parameters by their controller FMU names: `C` (eq. 27's basin
/// size), `C_out` (the hand-back distance), `start_settle` (steps of the walking law after the start's first), `reference` (the H-infinity reference's form: 1, 2, 3), `qp` (which laws the torque allocation takes: 0, 1, 2, [`crate::allocation`]) and the
/// allocation's limits `mu_c`, `f_min`, `cop_margin`, `tau_max`.
pub fn supervisor_names() -> Vec<&'static str> {
    let mut v = vec!["C", "C_out", "reference", "start_settle", "qp"];
    v.extend(crate::allocation::AllocationParams::NAMES);
    v
}

/// Sets the hybrid controller's parameter `name` (one of [`supervisor_names`]).
pub fn set_supervisor(h: &mut crate::hybrid::HybridParams, name: &str, v: f64) -> Result<(), String> {
    use crate::allocation::{AllocationParams, AllocationScope};
    match name {
        "C" => h.c = v,
        "C_out" => h.c_out = v,
        "start_settle" if v.fract() == 0.0 && (0.0..=1000.0).contains(&v) => h.settle_steps = v as i32,
        "start_settle" => return Err(format!("start_settle must be a count of steps, 0 to 1000, got {v}")),
        "reference" => {
            h.reference =
                crate::hybrid::ReferenceKind::from_code(v as i32).filter(|_| v.fract() == 0.0).ok_or_else(|| {
                    format!("reference must be 1 (quintic), 2 (cycle blend) or 3 (phase-indexed), got {v}")
                })?
        }
        "qp" => {
            h.allocation.apply = AllocationScope::from_code(v as i32)
                .filter(|_| v.fract() == 0.0)
                .ok_or_else(|| format!("qp must be 0 (off), 1 (H-infinity) or 2 (every law), got {v}"))?
        }
        _ => match AllocationParams::NAMES.iter().position(|n| *n == name) {
            Some(i) => *h.allocation.value_mut(i) = v,
            None => {
                return Err(format!(
                    "not a parameter of the hybrid controller ({}): {name:?}",
                    supervisor_names().join(", ")
                ))
            }
        },
    }
    Ok(())
}

/// The hybrid controller's parameter `name` (one of [`supervisor_names`]).
pub fn get_supervisor(h: &crate::hybrid::HybridParams, name: &str) -> Result<f64, String> {
    let mut h = *h;
    match name {
        "C" => Ok(h.c),
        "C_out" => Ok(h.c_out),
        "start_settle" => Ok(h.settle_steps as f64),
        "reference" => Ok(h.reference.code() as f64),
        "qp" => Ok(h.allocation.apply.code() as f64),
        _ => match crate::allocation::AllocationParams::NAMES.iter().position(|n| *n == name) {
            Some(i) => Ok(*h.allocation.value_mut(i)),
            None => Err(format!("not a parameter of the hybrid controller: {name:?}")),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_gait_loads() {
        for n in names() {
            let g = builtin(n).unwrap();
            assert_eq!(g.name, n);
            g.plant_params().unwrap();
            g.controller_params().unwrap();
            g.hybrid_params().unwrap();
        }
        assert!(names().contains(&DEFAULT_GAIT));
    }

    #[test]
    fn the_lean_back_gait_is_todays_default() {
        let g = builtin("lean-back").unwrap();
        assert_eq!(g.plant_params().unwrap(), Params { phi: g.slope, ..Params::walking_preset() });
        let c = ControllerParams { phi: g.slope, phi0: g.slope, ..ControllerParams::default() };
        assert_eq!(g.controller_params().unwrap(), c);
        assert_eq!(g.fixed_point, plant::WALKING_GAIT_X0);
    }

    #[test]
    fn names_are_checked() {
        let e = builtin("no-such").unwrap_err();
        assert!(e.0.contains("lean-back"), "{e}");
        let mut c = ControllerParams::default();
        for n in all_controller_names() {
            set_controller(&mut c, &n, 0.125).unwrap();
            assert_eq!(get_controller(&c, &n).unwrap(), 0.125);
        }
        assert_eq!((c.model.m[2], c.model.inertia[5], c.phi0), (0.125, 0.125, 0.125));
        assert!(set_controller(&mut c, "Kp9", 1.0).is_err());
        assert!(set_controller(&mut c, "m[7]", 1.0).is_err());
        let mut p = Params::default();
        set_plant(&mut p, "K0", -3.0).unwrap();
        assert_eq!(p.k0, -3.0);
        assert_eq!(get_plant(&p, "K0").unwrap(), -3.0);
        for (i, n) in plant_names().iter().enumerate() {
            set_plant(&mut p, n, i as f64).unwrap();
            assert_eq!(get_plant(&p, n).unwrap(), i as f64);
        }
        assert_eq!((p.m[0], p.l[0], p.inertia[5], p.landing_tol), (0.0, 6.0, 23.0, 30.0));
        for bad in ["m[0]", "m[7]", "q0[1]", "x[1]", "m[1"] {
            assert!(set_plant(&mut p, bad, 1.0).is_err(), "{bad}");
        }
        let text = include_str!("../resources/gaits/lean-back.json").replace("\"lean-back\"", "\"x\"");
        assert!(Gait::from_json(&text).is_ok());
        let bad = text.replace("\"K0\"", "\"K9\"");
        assert!(Gait::from_json(&bad).unwrap_err().0.contains("K9"));
    }
}
