//! SVG plots of a [`Recording`] (plotters, SVG backend: no system fonts).
//!
//! * `joints.svg` (Fig 4): `q[1..6]` and `qd[1..6]` against time;
//! * `phase_planes.svg` (Fig 5): `qd[i]` against `q[i]`, one panel per joint;
//! * `stick.svg` (Fig 6): the robot's segments at 8 instants of the last
//!   complete step, from `q` with `plant::kinematics` (slope frame: Y along
//!   the slope, Z normal to it).

use cosim::{CoSim, Recording};
use plant::kinematics::{position, BodyPoint};
use plant::Params;
use plotters::prelude::*;
use std::path::Path;

fn err<E: std::fmt::Debug>(what: &Path) -> impl Fn(E) -> String + '_ {
    move |e| format!("plot {}: {e:?}", what.display())
}

fn col(rec: &Recording, name: &str) -> Result<Vec<f64>, String> {
    rec.column(name).ok_or_else(|| format!("plot: the recording has no column {name}"))
}

/// Row ranges between the ground collisions (where `step` increments), so
/// that the jumps of the relabelling are not drawn as lines.
fn pieces(rec: &Recording) -> Vec<std::ops::Range<usize>> {
    let n = rec.rows();
    let Some(steps) = rec.column("step") else { return std::iter::once(0..n).collect() };
    let mut v = Vec::new();
    let mut a = 0;
    for i in 1..n {
        if steps[i] > steps[i - 1] {
            v.push(a..i);
            a = i;
        }
    }
    v.push(a..n);
    v
}

fn range(vs: &[&[f64]]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in vs {
        for &x in v.iter() {
            if x.is_finite() {
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad, hi + pad)
}

/// Writes `joints.svg`, `phase_planes.svg` and `stick.svg` into `dir`
/// (created if needed). `params` gives the segment lengths for the stick figure.
pub fn write_plots(dir: &Path, rec: &Recording, params: &Params) -> Result<Vec<std::path::PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let j = dir.join("joints.svg");
    joints(&j, rec)?;
    let p = dir.join("phase_planes.svg");
    phase_planes(&p, rec)?;
    let s = dir.join("stick.svg");
    stick(&s, rec, params)?;
    Ok(vec![j, p, s])
}

fn joints(path: &Path, rec: &Recording) -> Result<(), String> {
    let t = col(rec, "time")?;
    let q: Vec<Vec<f64>> = (1..=6).map(|i| col(rec, &format!("q[{i}]"))).collect::<Result<_, _>>()?;
    let qd: Vec<Vec<f64>> = (1..=6).map(|i| col(rec, &format!("qd[{i}]"))).collect::<Result<_, _>>()?;
    let root = SVGBackend::new(path, (1100, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let areas = root.split_evenly((2, 1));
    let (t0, t1) = (t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(1.0).max(1e-9));
    for (k, (series, title, unit)) in
        [(&q, "joint positions q[i]", "rad"), (&qd, "joint velocities qd[i]", "rad/s")].into_iter().enumerate()
    {
        let refs: Vec<&[f64]> = series.iter().map(|v| v.as_slice()).collect();
        let (lo, hi) = range(&refs);
        let mut chart = ChartBuilder::on(&areas[k])
            .caption(title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(t0..t1, lo..hi)
            .map_err(err(path))?;
        chart.configure_mesh().x_desc("t (s)").y_desc(unit).draw().map_err(err(path))?;
        for (i, v) in series.iter().enumerate() {
            let c = Palette99::pick(i).to_rgba();
            let name = if k == 0 { format!("q[{}]", i + 1) } else { format!("qd[{}]", i + 1) };
            for (m, r) in pieces(rec).into_iter().enumerate() {
                let a = chart
                    .draw_series(LineSeries::new(r.map(|j| (t[j], v[j])), c.stroke_width(1)))
                    .map_err(err(path))?;
                if m == 0 {
                    a.label(name.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err(path))?;
    }
    root.present().map_err(err(path))
}

fn phase_planes(path: &Path, rec: &Recording) -> Result<(), String> {
    let root = SVGBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let areas = root.split_evenly((2, 3));
    for i in 1..=6 {
        let q = col(rec, &format!("q[{i}]"))?;
        let qd = col(rec, &format!("qd[{i}]"))?;
        let (x0, x1) = range(&[&q]);
        let (y0, y1) = range(&[&qd]);
        let mut chart = ChartBuilder::on(&areas[i - 1])
            .caption(format!("joint {i}"), ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err(path))?;
        chart
            .configure_mesh()
            .x_desc(format!("q[{i}] (rad)"))
            .y_desc(format!("qd[{i}] (rad/s)"))
            .draw()
            .map_err(err(path))?;
        for r in pieces(rec) {
            chart.draw_series(LineSeries::new(r.map(|j| (q[j], qd[j])), BLUE.stroke_width(1))).map_err(err(path))?;
        }
    }
    root.present().map_err(err(path))
}

/// Row range `[a, b]` of the last complete step (between the last two
/// increments of `step`; the first step or the whole run if there are fewer).
pub fn last_step_rows(rec: &Recording) -> Option<(usize, usize)> {
    let n = rec.rows();
    if n == 0 {
        return None;
    }
    let steps = rec.column("step")?;
    let inc: Vec<usize> = (1..n).filter(|&i| steps[i] > steps[i - 1]).collect();
    Some(match inc.len() {
        0 => (0, n - 1),
        1 => (0, inc[0] - 1),
        k => (inc[k - 2], inc[k - 1] - 1),
    })
}

fn stick(path: &Path, rec: &Recording, params: &Params) -> Result<(), String> {
    let (a, b) = last_step_rows(rec).ok_or_else(|| "plot: empty recording".to_string())?;
    let qi: Vec<usize> = (1..=6)
        .map(|i| rec.column_index(&format!("q[{i}]")).ok_or(format!("plot: no q[{i}]")))
        .collect::<Result<_, _>>()?;
    let toe = rec.column_index("toe_y");
    let ti = rec.column_index("time").ok_or("plot: no time")?;
    let n_poses = 8usize;
    let picks: Vec<usize> =
        (0..n_poses).map(|k| a + ((b - a) as f64 * k as f64 / (n_poses - 1) as f64).round() as usize).collect();
    let chain = [
        (BodyPoint::StanceToe, BodyPoint::StanceHeel),
        (BodyPoint::StanceHeel, BodyPoint::Hip),
        (BodyPoint::Hip, BodyPoint::TorsoTop),
        (BodyPoint::Hip, BodyPoint::SwingKnee),
        (BodyPoint::SwingKnee, BodyPoint::SwingHeel),
        (BodyPoint::SwingHeel, BodyPoint::SwingToe),
    ];
    let mut poses = Vec::new();
    for &r in &picks {
        let row = rec.row(r);
        let q: [f64; 6] = std::array::from_fn(|i| row[qi[i]]);
        let off = toe.map_or(0.0, |j| row[j]);
        let segs: Vec<((f64, f64), (f64, f64))> = chain
            .iter()
            .map(|&(p0, p1)| {
                let u = position(params, &q, p0);
                let v = position(params, &q, p1);
                ((u[0] + off, u[1]), (v[0] + off, v[1]))
            })
            .collect();
        poses.push((row[ti], segs));
    }
    let ys: Vec<f64> = poses.iter().flat_map(|(_, s)| s.iter().flat_map(|&((a, _), (b, _))| [a, b])).collect();
    let zs: Vec<f64> = poses.iter().flat_map(|(_, s)| s.iter().flat_map(|&((_, a), (_, b))| [a, b])).collect();
    let (y0, y1) = range(&[&ys]);
    let (_, z1) = range(&[&zs]);
    let z0 = -0.05;
    // Equal scales on both axes.
    let w = 1000u32;
    let h = ((w as f64 - 80.0) * (z1 - z0) / (y1 - y0) + 110.0).clamp(200.0, 1400.0) as u32;
    let root = SVGBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let title = format!("stick figure, t = {:.3} .. {:.3} s (slope frame)", poses[0].0, poses[n_poses - 1].0);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(y0..y1, z0..z1)
        .map_err(err(path))?;
    chart.configure_mesh().x_desc("Y along the slope (m)").y_desc("Z (m)").draw().map_err(err(path))?;
    chart.draw_series(LineSeries::new([(y0, 0.0), (y1, 0.0)], BLACK.stroke_width(2))).map_err(err(path))?;
    for (k, (_, segs)) in poses.iter().enumerate() {
        let shade = 0.25 + 0.75 * k as f64 / (n_poses - 1) as f64;
        for (s, &(u, v)) in segs.iter().enumerate() {
            // Stance side blue, torso black, swing side red.
            let c = match s {
                0 | 1 => BLUE.mix(shade),
                2 => BLACK.mix(shade),
                _ => RED.mix(shade),
            };
            chart.draw_series(LineSeries::new([u, v], c.stroke_width(2))).map_err(err(path))?;
        }
    }
    root.present().map_err(err(path))
}

/// The plant FMU's segment geometry (`l[i]`, `c[i]`) as [`Params`] for [`write_plots`] (the
/// rest are defaults).
pub fn plant_geometry(cosim: &CoSim) -> Result<Params, String> {
    let mut p = Params::default();
    for i in 0..6 {
        p.l[i] = cosim.plant_real(&format!("l[{}]", i + 1))?;
        p.c[i] = cosim.plant_real(&format!("c[{}]", i + 1))?;
    }
    Ok(p)
}
