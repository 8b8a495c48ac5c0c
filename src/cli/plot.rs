//! The replay's SVG plot: mass with its 95 % band, the EKF, the truth
//! where a simulation sidecar says it, the land-now limit, and the alerts
//! as labelled vertical lines; one panel per log.

use anyhow::Context;
use massest::replay::{Row, Summary};
use plotters::prelude::*;
use std::path::Path;

/// The truth of a simulated flight: mass before and after a payload step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// Mass at the start, kg.
    pub mass_kg: f64,
    /// Log time and new mass of a payload step.
    pub step: Option<(f64, f64)>,
}

impl Truth {
    /// The mass at log time `t`.
    pub fn at(&self, t: f64) -> f64 {
        match self.step {
            Some((at, m)) if t >= at => m,
            _ => self.mass_kg,
        }
    }

    /// Reads `FILE.json` beside a log written by `massest simulate`.
    pub fn of_log(log: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(format!("{}.json", log.display())).ok()?;
        let v: serde_json::Value = serde_json::from_str(&text).ok()?;
        let mass_kg = v["mass_kg"].as_f64()?;
        let step = v["payload"]["at_log_s"]
            .as_f64()
            .zip(v["final_mass_kg"].as_f64());
        Some(Self { mass_kg, step })
    }
}

/// One panel's data.
pub struct Panel<'a> {
    pub name: String,
    pub rows: &'a [Row],
    pub summary: &'a Summary,
    pub truth: Option<Truth>,
    /// The land-now limit (alerts.max_mass_kg), drawn where masses are.
    pub limit_kg: Option<f64>,
}

/// The colours of the alerts: LAND NOW red, a payload warning orange.
const LAND: RGBColor = RED;
const PAYLOAD: RGBColor = RGBColor(230, 140, 0);

pub fn draw(path: &Path, panels: &[Panel<'_>]) -> anyhow::Result<()> {
    let root = SVGBackend::new(path, (1000, 380 * panels.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    for (area, p) in root
        .split_evenly((panels.len().max(1), 1))
        .iter()
        .zip(panels)
    {
        draw_panel(area, p).with_context(|| format!("plotting {}", p.name))?;
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel<'_>,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let mass = p.rows.iter().any(|r| r.mass_kg.is_some());
    // (t, value, sd): the mass where calibrated, else the roll ratio
    let series: Vec<(f64, f64, f64)> = p
        .rows
        .iter()
        .filter_map(|r| {
            if mass {
                Some((r.t_s, r.mass_kg?, r.mass_sd_kg.unwrap_or(0.0)))
            } else {
                Some((r.t_s, r.a_roll?, r.a_roll_sd.unwrap_or(0.0)))
            }
        })
        .collect();
    let t_max = p.rows.last().map_or(1.0, |r| r.t_s).max(1.0);
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (_, v, sd) in &series {
        lo = lo.min(v - 2.0 * sd);
        hi = hi.max(v + 2.0 * sd);
    }
    if let Some(t) = p.truth.filter(|_| mass) {
        lo = lo.min(t.mass_kg.min(t.at(t_max)));
        hi = hi.max(t.mass_kg.max(t.at(t_max)));
    }
    let limit = p.limit_kg.filter(|_| mass);
    if let Some(l) = limit {
        hi = hi.max(l);
    }
    if !lo.is_finite() || !hi.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.1).max(1e-3);
    let title = format!("{}: {}", p.name, p.summary.status.name());
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_max, (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .x_desc("log time [s]")
        .y_desc(if mass {
            "mass [kg]"
        } else {
            "a = lambda/m [1/s]"
        })
        .draw()?;
    if series.len() >= 2 {
        let mut band: Vec<(f64, f64)> = series
            .iter()
            .map(|(t, v, sd)| (*t, v + 1.96 * sd))
            .collect();
        band.extend(series.iter().rev().map(|(t, v, sd)| (*t, v - 1.96 * sd)));
        chart
            .draw_series(std::iter::once(Polygon::new(band, BLUE.mix(0.15))))?
            .label("95 % band")
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], BLUE.mix(0.15).filled())
            });
    }
    chart
        .draw_series(LineSeries::new(
            series.iter().map(|(t, v, _)| (*t, *v)),
            BLUE.stroke_width(2),
        ))?
        .label(if mass { "IV mass" } else { "IV ratio (roll)" })
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    if mass {
        let ekf: Vec<(f64, f64)> = p
            .rows
            .iter()
            .filter_map(|r| Some((r.t_s, r.mass_ekf_kg?)))
            .collect();
        chart
            .draw_series(LineSeries::new(ekf, GREEN.stroke_width(1)))?
            .label("EKF mass")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
        if let Some(truth) = p.truth {
            let mut pts = vec![(0.0, truth.mass_kg)];
            if let Some((at, m)) = truth.step {
                pts.extend([(at, truth.mass_kg), (at, m)]);
            }
            pts.push((t_max, truth.at(t_max)));
            chart
                .draw_series(LineSeries::new(pts, BLACK.stroke_width(1)))?
                .label("truth")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        }
    }
    if let Some(l) = limit {
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, l), (t_max, l)],
                8,
                5,
                LAND.stroke_width(1),
            ))?
            .label(format!("land-now limit {l:.2} kg"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], LAND));
    }
    // one legend entry per kind of alert, a label at the top of each line
    let mut labelled = (false, false);
    for a in &p.summary.alerts {
        let land = a.text.starts_with("LAND NOW");
        let (color, name) = if land {
            (LAND, "LAND NOW")
        } else {
            (PAYLOAD, "payload")
        };
        let line = chart.draw_series(std::iter::once(PathElement::new(
            vec![(a.t_s, lo - pad), (a.t_s, hi + pad)],
            color.stroke_width(1),
        )))?;
        let first = if land {
            &mut labelled.0
        } else {
            &mut labelled.1
        };
        if !*first {
            *first = true;
            line.label(if land {
                "LAND NOW alert"
            } else {
                "payload warning"
            })
            .legend(move |(x, y)| PathElement::new(vec![(x + 10, y - 6), (x + 10, y + 6)], color));
        }
        chart.draw_series(std::iter::once(Text::new(
            format!("{name} {:.0} s", a.t_s),
            (a.t_s, hi + pad * if land { 0.75 } else { 0.4 }),
            ("sans-serif", 11).into_font().color(&color),
        )))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}
