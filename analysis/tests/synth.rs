//! `biped synth`: the committed gains file parses and meets the LMIs on the fine grid; a fresh
//! synthesis on the paper's grid (toe phase, the one the gait uses) verifies.

use controller::hinf::HinfSchedule;
use controller::lpv::Phase;
use plant::dynamics::Model;
use plant::Params;
use synth::biped::{synthesize_phase, verify_hinf_design, BipedSynthConfig, PAPER_GAMMA};

const GAINS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../controller/resources/hinf_gains.json");

#[test]
fn committed_gains_parse_and_verify_on_the_fine_grid() {
    let text = std::fs::read_to_string(GAINS).unwrap();
    let s = HinfSchedule::from_json(&text).unwrap();
    let model = Model::new(&Params::walking_preset());
    for g in [&s.flat, &s.toe] {
        let d = &g.design;
        assert!(d.verification_grid.iter().all(|&n| n >= 3 * d.grid[0]), "fine grid {:?}", d.verification_grid);
        let v = verify_hinf_design(&model, d).unwrap();
        println!(
            "{}: gamma {} (min {}), re-verified worst margin {:.3e} ({}), recorded {:.3e}",
            d.phase, d.gamma, d.gamma_min, v.worst_margin, v.worst, d.verified_worst_eigenvalue
        );
        assert!(v.worst_margin >= -1e-6, "{}: {v:?}", d.phase);
        assert!((v.worst_margin - d.verified_worst_eigenvalue).abs() <= 1e-9 * (1.0 + v.worst_margin.abs()));
        assert!(d.gamma_min <= d.gamma && d.gamma_min >= 1.0 - 1e-6);
        // The gain is finite everywhere in the box.
        assert!(g.gain(&[0.3, -0.4, 0.8]).is_some() && g.gain(&[0.0; 3]).is_some());
    }
}

#[test]
fn toe_design_on_the_paper_grid_verifies() {
    let (q, qd, phase, _t) = analysis::synthesis::reference_state().unwrap();
    assert_eq!(phase, 2, "the gait rotates about the toe half-way to the knee strike");
    let model = Model::new(&Params::walking_preset());
    let cfg = BipedSynthConfig::paper(Phase::Toe, q, qd);
    let r = synthesize_phase(&model, &cfg, None).unwrap();
    let d = &r.design;
    println!(
        "toe: gamma_min {:.6}, gamma {}, margin {:.3e} (design margin {}, {} attempt(s)), t {:.4}; {} + {} LMIs, {:.1} + {:.1} s",
        d.gamma_min, d.gamma, d.verified_worst_eigenvalue, r.design_margin, r.design_attempts, r.x_lower_bound, r.min_gamma.lmis, r.fixed_gamma.lmis, r.min_gamma.solve_seconds, r.fixed_gamma.solve_seconds
    );
    assert!(d.gamma_min >= 1.0 - 1e-6 && d.gamma_min < PAPER_GAMMA);
    assert_eq!(d.gamma, PAPER_GAMMA);
    assert!(d.verified_worst_eigenvalue >= -1e-6);
    assert_eq!(r.verification.n_points, 729);
    // 5^3 = 125 vertex LMIs (sin rho_i = 0 on the middle plane) + 8 distinct X(rho).
    assert_eq!(r.fixed_gamma.lmis, 133);
    assert!(r.x_lower_bound > 0.0);
}

const UPRIGHT_GAINS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../controller/resources/gains/upright.json");

/// The design model of a gait: its controller's model copy on its slope.
fn gait_model(g: &controller::gaits::Gait) -> Model {
    let c = g.controller_params().unwrap();
    Model::new(&Params { phi: c.phi, ..c.model })
}

#[test]
fn the_upright_gains_are_its_own_verify_and_are_refused_for_another_gait() {
    use controller::hinf::HinfGains;
    let g = controller::gaits::builtin("upright").unwrap();
    let file = HinfGains::from_json(&std::fs::read_to_string(UPRIGHT_GAINS).unwrap()).unwrap();
    assert_eq!(file.gait.as_deref(), Some("upright"));
    file.check_made_with(&g.controller_params().unwrap()).unwrap();
    let other = controller::gaits::builtin("lean-back").unwrap().controller_params().unwrap();
    let e = file.check_made_with(&other).unwrap_err();
    assert!(e.0.contains("upright"), "{e}");
    // the built-in copy is this file
    assert_eq!(analysis::experiment::builtin_gains_for(&g), std::fs::read_to_string(UPRIGHT_GAINS).unwrap());
    let model = gait_model(&g);
    for d in [&file.flat, &file.toe] {
        let v = verify_hinf_design(&model, d).unwrap();
        assert!(v.worst_margin >= -1e-6, "{}: {v:?}", d.phase);
        assert!((v.worst_margin - d.verified_worst_eigenvalue).abs() <= 1e-9 * (1.0 + v.worst_margin.abs()));
    }
}

/// `biped synth --gait upright` reproduces the shipped toe design: the gain at the reference
/// (rho = 0) within 2 % of its largest entry (the interior-point solution moves with the
/// factorisation's rounding; docs/synthesis.md).
#[test]
fn the_upright_toe_design_is_reproduced_by_its_command() {
    use analysis::synthesis::{
        gait_design_points, GAIT_BOX_MARGIN, GAIT_DESIGN_MARGIN, GAIT_Q_WEIGHT, GAIT_RATE_FACTOR,
    };
    use controller::hinf::{HinfGain, HinfSchedule};
    let g = controller::gaits::builtin("upright").unwrap();
    let points = gait_design_points(&g, GAIT_BOX_MARGIN, GAIT_RATE_FACTOR).unwrap();
    assert_eq!(points.iter().map(|p| p.phase).collect::<Vec<_>>(), [Phase::Flat, Phase::Toe], "{points:?}");
    let p = points[1];
    let mut cfg = BipedSynthConfig::paper(Phase::Toe, p.q, p.qd);
    cfg.q_weight *= GAIT_Q_WEIGHT;
    cfg.design_margin = GAIT_DESIGN_MARGIN;
    (cfg.rho_box, cfg.rho_rate) = (p.rho_box, p.rho_rate);
    let r = synthesize_phase(&gait_model(&g), &cfg, None).unwrap();
    let shipped = HinfSchedule::from_json(&std::fs::read_to_string(UPRIGHT_GAINS).unwrap()).unwrap();
    assert_eq!(shipped.toe.design.reference_q, p.q);
    assert_eq!(shipped.toe.design.rho_box, p.rho_box);
    let new = HinfGain::new(r.design.clone()).unwrap();
    let (a, b) = (new.gain(&[0.0; 3]).unwrap().k, shipped.toe.gain(&[0.0; 3]).unwrap().k);
    let rel = (a - b).amax() / b.amax();
    println!("upright toe: max |K| {:.3}, regenerated differs by {rel:.2e} of it", b.amax());
    assert!(rel < 2e-2, "{rel}");
}
