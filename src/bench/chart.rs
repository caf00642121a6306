//! Text line charts for the terminal: step curves drawn as marker characters on a grid, with
//! axes and a legend. Plain ASCII, so they survive any terminal, log file or Markdown block.

/// Markers, one per series, in order.
const MARKERS: &[char] = &['*', 'o', '+', 'x', '#', '@', '%', '&', '=', '~'];

/// One curve: its label and points `(x, y)` with y in [0, 1], x increasing. Between points
/// the curve holds its last value (the curves here are step functions).
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// The value at `x`: the last point at or before it; 0 before the first.
    pub fn at(&self, x: f64) -> f64 {
        self.points
            .iter()
            .take_while(|(px, _)| *px <= x + 1e-9)
            .last()
            .map_or(0.0, |(_, y)| *y)
    }
}

/// Draws the series on a `width` × `height` grid (at least 10 × 4) with a y axis in percent.
pub fn line_chart(
    title: &str,
    x_label: &str,
    series: &[Series],
    width: usize,
    height: usize,
) -> String {
    let (w, h) = (width.max(10), height.max(4));
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let mut out = format!("{title}\n");
    if !x0.is_finite() || !x1.is_finite() {
        out.push_str("  (no data)\n");
        return out;
    }
    let span = if x1 > x0 { x1 - x0 } else { 1.0 };
    let mut grid = vec![vec![' '; w]; h];
    for (i, s) in series.iter().enumerate() {
        let m = MARKERS[i % MARKERS.len()];
        for (c, col) in (0..w).map(|c| (c, x0 + span * c as f64 / (w - 1) as f64)) {
            let y = s.at(col).clamp(0.0, 1.0);
            let r = ((1.0 - y) * (h - 1) as f64).round() as usize;
            let cell = &mut grid[r.min(h - 1)][c];
            // Overlapping curves: the first series drawn keeps the cell.
            if *cell == ' ' {
                *cell = m;
            }
        }
    }
    for (r, line) in grid.iter().enumerate() {
        let label = if r == 0 {
            "100%"
        } else if r == h - 1 {
            "  0%"
        } else if r == (h - 1) / 2 {
            " 50%"
        } else {
            "    "
        };
        let text: String = line.iter().collect();
        out.push_str(&format!("{label} |{}\n", text.trim_end()));
    }
    out.push_str(&format!("     +{}\n", "-".repeat(w)));
    let left = format!("{x0}");
    let right = format!("{x1}");
    let gap = w.saturating_sub(left.len() + right.len());
    out.push_str(&format!("      {left}{}{right}\n", " ".repeat(gap)));
    out.push_str(&format!("      {x_label}\n"));
    for (i, s) in series.iter().enumerate() {
        out.push_str(&format!(
            "      {} {}\n",
            MARKERS[i % MARKERS.len()],
            s.label
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rising_curve_starts_low_and_ends_at_the_top() {
        let s = Series {
            label: "agent".into(),
            points: vec![(0.0, 0.0), (5.0, 0.5), (10.0, 1.0)],
        };
        let chart = line_chart("t", "steps", std::slice::from_ref(&s), 20, 5);
        let lines: Vec<&str> = chart.lines().collect();
        assert_eq!(lines[0], "t");
        // Top row (100%) holds the marker only at the right end; bottom row at the left.
        assert!(lines[1].starts_with("100% |") && lines[1].trim_end().ends_with('*'));
        assert!(lines[5].starts_with("  0% |*"));
        assert!(!lines[1][6..].trim_end().starts_with('*'));
        assert!(chart.contains("* agent"));
        assert_eq!(s.at(7.0), 0.5);
        assert_eq!(s.at(-1.0), 0.0);
    }

    #[test]
    fn no_points_says_so() {
        assert!(line_chart("t", "x", &[], 20, 5).contains("no data"));
    }
}
