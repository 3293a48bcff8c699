//! The plots of a sweep, SVG (plotters) and PNG (the SVG rendered by resvg): a basin map over a two-quantity grid, the share of each outcome against each varied quantity, and for random sampling a histogram of the steps walked.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use resvg::usvg::fontdb;

use crate::classify::Outcome;
use crate::spec::Sampling;
use crate::Row;

/// The colour of each outcome ([`Outcome::ALL`] order): green, blue, red, grey.
const COLOURS: [RGBColor; 4] =
    [RGBColor(44, 160, 44), RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(140, 140, 140)];

/// Bins of a fraction curve over randomly drawn values.
pub const RANDOM_BINS: usize = 20;

fn colour(o: Outcome) -> RGBColor {
    COLOURS[Outcome::ALL.iter().position(|&x| x == o).expect("every outcome")]
}

fn e<E: std::fmt::Display>(x: E) -> String {
    format!("plot: {x}")
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Draws into an SVG of `size` and writes `dir/name.svg` and `dir/name.png`.
fn write(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<(), String>,
) -> Result<Vec<PathBuf>, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        draw(&root)?;
        root.present().map_err(e)?;
    }
    let svg_path = dir.join(format!("{name}.svg"));
    std::fs::write(&svg_path, &svg).map_err(|x| format!("{}: {x}", svg_path.display()))?;
    let png_path = dir.join(format!("{name}.png"));
    render_png(&svg, &png_path)?;
    Ok(vec![svg_path, png_path])
}

/// The system's fonts, loaded once; `sans-serif` is DejaVu Sans if there is one, else the first family.
fn fonts() -> Arc<fontdb::Database> {
    static DB: OnceLock<Arc<fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = fontdb::Database::new();
        db.load_system_fonts();
        let families: Vec<String> = db.faces().flat_map(|f| f.families.iter().map(|x| x.0.clone())).collect();
        if let Some(f) = families.iter().find(|f| *f == "DejaVu Sans").or(families.first()) {
            db.set_sans_serif_family(f.clone());
        }
        Arc::new(db)
    })
    .clone()
}

/// Renders `svg` to a PNG at `path` (text needs a system font, e.g. Debian's fonts-dejavu-core).
pub fn render_png(svg: &str, path: &Path) -> Result<(), String> {
    let opt = resvg::usvg::Options { fontdb: fonts(), ..Default::default() };
    let tree = resvg::usvg::Tree::from_str(svg, &opt).map_err(e)?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("plot: empty image")?;
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.save_png(path).map_err(|x| format!("{}: {x}", path.display()))
}

/// The spacing of sorted distinct values (1 for a single one).
fn spacing(v: &[f64]) -> f64 {
    let d = v.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
    if d.is_finite() && d > 0.0 {
        d
    } else {
        1.0
    }
}

fn distinct(rows: &[Row], j: usize) -> Vec<f64> {
    let mut v: Vec<f64> = rows.iter().map(|r| r.values[j]).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Outcome over the grid of quantities `0` (x) and `1` (y): one cell per run.
pub fn basin_map(dir: &Path, rows: &[Row], names: [&str; 2], title: &str) -> Result<Vec<PathBuf>, String> {
    let (xs, ys) = (distinct(rows, 0), distinct(rows, 1));
    let (dx, dy) = (spacing(&xs), spacing(&ys));
    let xr = xs[0] - dx / 2.0..xs[xs.len() - 1] + dx / 2.0;
    let yr = ys[0] - dy / 2.0..ys[ys.len() - 1] + dy / 2.0;
    write(dir, "basin", (900, 760), |root| {
        let mut chart = frame(root, title, (xr, yr), (names[0], names[1]), false)?;
        chart
            .draw_series(rows.iter().map(|r| {
                let (x, y) = (r.values[0], r.values[1]);
                Rectangle::new(
                    [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                    colour(r.result.outcome).filled(),
                )
            }))
            .map_err(e)?;
        legend(&mut chart, rows)?;
        Ok(())
    })
}

/// Adds a legend entry for each outcome present.
fn legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, rows: &[Row]) -> Result<(), String> {
    for o in Outcome::ALL {
        let n = rows.iter().filter(|r| r.result.outcome == o).count();
        if n == 0 {
            continue;
        }
        let c = colour(o);
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
            .map_err(e)?
            .label(format!("{} ({n})", o.name()))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
    }
    draw_labels(chart)
}

type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The series' labels, upper right.
fn draw_labels<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(e)
}

/// A chart over `x` and `y` with its title and axis names (a mesh unless `mesh` is false).
fn frame<'a, 'b>(
    root: &'a Area<'b>,
    title: &str,
    (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
    (x_desc, y_desc): (&str, &str),
    mesh: bool,
) -> Result<Chart<'a, 'b>, String> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)
        .map_err(e)?;
    let mut m = chart.configure_mesh();
    if !mesh {
        m.disable_mesh();
    }
    m.x_desc(x_desc).y_desc(y_desc).label_style(("sans-serif", 15)).draw().map_err(e)?;
    Ok(chart)
}

/// The share of each outcome against quantity `j`: per grid value, or over [`RANDOM_BINS`] bins.
pub fn fractions(dir: &Path, rows: &[Row], j: usize, name: &str, sampling: Sampling) -> Result<Vec<PathBuf>, String> {
    let xs = distinct(rows, j);
    let (lo, hi) = (xs[0], xs[xs.len() - 1]);
    let key = |v: f64| -> f64 {
        match sampling {
            Sampling::Grid => v,
            Sampling::Random { .. } if hi > lo => {
                let w = (hi - lo) / RANDOM_BINS as f64;
                let b = (((v - lo) / w) as usize).min(RANDOM_BINS - 1);
                lo + (b as f64 + 0.5) * w
            }
            Sampling::Random { .. } => v,
        }
    };
    let mut groups: BTreeMap<u64, (f64, [usize; 4])> = BTreeMap::new();
    for r in rows {
        let x = key(r.values[j]);
        let k = Outcome::ALL.iter().position(|&o| o == r.result.outcome).expect("every outcome");
        // order by value: the bits of a finite f64 shifted to sort like the number
        let bits = x.to_bits() ^ if x.is_sign_negative() { u64::MAX } else { 1 << 63 };
        groups.entry(bits).or_insert((x, [0; 4])).1[k] += 1;
    }
    let pad = if hi > lo { 0.02 * (hi - lo) } else { 0.5 };
    let file = format!("fractions_{}", file_name(name));
    write(dir, &file, (900, 560), |root| {
        let title = format!("share of each outcome against {name}");
        let mut chart = frame(root, &title, (lo - pad..hi + pad, 0.0..1.05), (name, "share of the runs"), true)?;
        for (k, o) in Outcome::ALL.iter().enumerate() {
            if groups.values().all(|g| g.1[k] == 0) {
                continue;
            }
            let c = colour(*o);
            let pts: Vec<(f64, f64)> =
                groups.values().map(|(x, n)| (*x, n[k] as f64 / n.iter().sum::<usize>() as f64)).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(e)?
                .label(o.name())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
            chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, c.filled()))).map_err(e)?;
        }
        draw_labels(&mut chart)
    })
}

/// A histogram of the steps walked, stacked by outcome.
pub fn histogram(dir: &Path, rows: &[Row], title: &str) -> Result<Vec<PathBuf>, String> {
    let max = rows.iter().map(|r| r.result.steps).max().unwrap_or(0);
    let mut counts = vec![[0usize; 4]; max + 1];
    for r in rows {
        let k = Outcome::ALL.iter().position(|&o| o == r.result.outcome).expect("every outcome");
        counts[r.result.steps][k] += 1;
    }
    let top = counts.iter().map(|c| c.iter().sum::<usize>()).max().unwrap_or(1).max(1);
    write(dir, "histogram", (900, 560), |root| {
        let range = (-0.5..max as f64 + 0.5, 0.0..top as f64 * 1.1);
        let mut chart = frame(root, title, range, ("steps walked", "runs"), true)?;
        let mut bars = Vec::new();
        for (s, c) in counts.iter().enumerate() {
            let mut base = 0.0;
            for (k, &n) in c.iter().enumerate() {
                if n > 0 {
                    let x = s as f64;
                    bars.push(Rectangle::new([(x - 0.4, base), (x + 0.4, base + n as f64)], COLOURS[k].filled()));
                    base += n as f64;
                }
            }
        }
        chart.draw_series(bars).map_err(e)?;
        legend(&mut chart, rows)
    })
}

/// A file-name part for a quantity: `plant.qd0[2]` -> `plant.qd0_2`.
pub fn file_name(name: &str) -> String {
    name.chars()
        .filter(|&c| c != ']')
        .map(|c| if c.is_ascii_alphanumeric() || c == '.' || c == '-' { c } else { '_' })
        .collect()
}
