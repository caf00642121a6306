//! SVG files of the success curves (plotters' SVG backend: no fonts, no system libraries).

use super::chart::Series;
use plotters::prelude::*;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot draw {name}: {detail}")]
    Draw { name: String, detail: String },
    #[error("cannot write {path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
}

/// Renders the series (y in [0, 1], shown in percent) as an SVG document.
pub fn render(title: &str, x_label: &str, series: &[Series]) -> Result<String, PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError::Draw {
        name: title.to_string(),
        detail: e.to_string(),
    };
    let x_max = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .fold(1.0_f64, f64::max);
    let x_min = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .fold(x_max, f64::min)
        .min(x_max - 1.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (860, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(x_min..x_max, 0.0..100.0)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("success rate (%)")
            .draw()
            .map_err(|e| err(&e))?;
        for (i, s) in series.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            // Step function: hold each value until the next point.
            let mut pts = Vec::with_capacity(s.points.len() * 2);
            for (j, &(x, y)) in s.points.iter().enumerate() {
                if j > 0 {
                    pts.push((x, s.points[j - 1].1 * 100.0));
                }
                pts.push((x, y * 100.0));
            }
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour));
        }
        if !series.is_empty() {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerRight)
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}

/// Writes [`render`]'s document to `path`.
pub fn write(path: &Path, title: &str, x_label: &str, series: &[Series]) -> Result<(), PlotError> {
    let svg = render(title, x_label, series)?;
    std::fs::write(path, svg).map_err(|source| PlotError::Write {
        path: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_document_with_one_path_per_series_and_the_legend() {
        let s = |label: &str, y: f64| Series {
            label: label.into(),
            points: vec![(0.0, 0.0), (10.0, y)],
        };
        let svg = render("curves", "steps", &[s("alpha", 0.5), s("beta", 1.0)]).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("alpha") && svg.contains("beta"));
        assert!(svg.matches("<polyline").count() >= 2);
    }
}
