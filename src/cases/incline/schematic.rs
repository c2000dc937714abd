//! The incline's schematic: the plane, the body, the forces. The geometry is computed here, the
//! markup is `templates/schematics/incline.svg`.

use serde_json::json;

use super::InclineSpec;
use crate::report::format::sig;

const SCHEMATIC: &str = include_str!("../../../templates/schematics/incline.svg");

/// A triangle-and-ball drawing of the problem with β, g and the contact forces.
pub(super) fn schematic(spec: &InclineSpec) -> String {
    let f = |v: f64| format!("{v}");
    let f1 = |v: f64| format!("{v:.1}");
    let beta = spec.angle();
    let (w, h) = (440.0, 300.0);
    let (x0, y0) = (40.0, 260.0);
    // The plane at its own angle: a shorter run for a steeper one, so that the rise stays within
    // the drawing (a fixed run capped the slope at 32°, and β = 45° was drawn at 32°). Only
    // beyond 62° is the slope drawn less steep than it is.
    let rise = 210.0;
    let run = (rise / beta.tan().max(1e-9)).clamp(110.0, 340.0);
    let (x1, y1) = (x0 + run, y0);
    let (x2, y2) = (x0, y0 - run * beta.tan().min(rise / run));
    // The plane's line is from (x0,y2) to (x1,y1); put the ball midway.
    let (dx, dy) = (x1 - x0, y1 - y2);
    let len = (dx * dx + dy * dy).sqrt();
    let (ux, uy) = (dx / len, dy / len); // downhill
    let (nx, ny) = (uy, -ux); // outward normal (up and right)
    let r = 34.0;
    let (cx, cy) = (x0 + 0.45 * dx + nx * r, y2 + 0.45 * dy + ny * r);
    let (px, py) = (cx - nx * r, cy - ny * r);
    let drawn_beta = (dy / dx).atan();
    let arrow = |x: f64, y: f64, ex: f64, ey: f64, colour: &str, label: &str, lx: f64, ly: f64| {
        let (label, sub) = label.split_once('_').unwrap_or((label, ""));
        json!({
            "x": f1(x), "y": f1(y), "ex": f1(ex), "ey": f1(ey), "lx": f1(lx), "ly": f1(ly),
            "colour": colour, "colour_id": colour.trim_start_matches('#'), "label": label, "sub": sub,
        })
    };
    let arc_r = 58.0;
    let rr = r + 9.0;
    let arrows = [
        // Gravity, straight down from the centre.
        arrow(cx, cy, cx, cy + 70.0, "#333333", "Mg", cx + 6.0, cy + 66.0),
        // Normal force at the contact, along the outward normal.
        arrow(
            px,
            py,
            px + nx * 62.0,
            py + ny * 62.0,
            "#0b5fa5",
            "f_n",
            px + nx * 62.0 + 8.0,
            py + ny * 62.0 + 4.0,
        ),
        // Friction at the contact, up the slope.
        arrow(
            px,
            py,
            px - ux * 60.0,
            py - uy * 60.0,
            "#b3261e",
            "f_s",
            px - ux * 60.0 - 24.0,
            py - uy * 60.0 - 6.0,
        ),
        // Rolling sense and downhill direction.
        arrow(
            cx + ux * (r + 18.0) + nx * 10.0,
            cy + uy * (r + 18.0) + ny * 10.0,
            cx + ux * (r + 70.0) + nx * 10.0,
            cy + uy * (r + 70.0) + ny * 10.0,
            "#1f7a3a",
            "v",
            cx + ux * (r + 74.0) + nx * 10.0,
            cy + uy * (r + 74.0) + ny * 10.0 + 4.0,
        ),
    ];
    let values = json!({
        "w": f(w), "h": f(h), "shape": spec.shape.name(),
        "heads": ["333333", "b3261e", "0b5fa5", "1f7a3a"],
        "x0": f(x0), "y0": f(y0), "x1": f(x1), "y1": f(y1), "x2": f1(x2), "y2": f1(y2),
        "ax": f1(x1 - arc_r), "ay": f1(y1), "arc_r": f(arc_r),
        "bx": f1(x1 - arc_r * drawn_beta.cos()), "by": f1(y1 - arc_r * drawn_beta.sin()),
        "tx": f1(x1 - arc_r - 78.0), "ty": f1(y1 - 10.0), "beta_deg": sig(spec.angle_deg, 4),
        "cx": f1(cx), "cy": f1(cy), "r": f(r),
        "rx": f1(cx - r * 0.94), "ry": f1(cy - r * 0.34), "rlx": f1(cx - r * 0.55), "rly": f1(cy - r * 0.3),
        "arrows": arrows,
        "rr": f1(rr), "a1x": f1(cx - rr * 0.5), "a1y": f1(cy - rr * 0.866),
        "a2x": f1(cx + rr * 0.5), "a2y": f1(cy - rr * 0.866), "tlx": f1(cx - 6.0), "tly": f1(cy - r - 16.0),
    });
    let ctx = tera::Context::from_value(values).unwrap_or_default();
    crate::report::schematic(SCHEMATIC, &ctx)
}
