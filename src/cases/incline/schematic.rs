//! The incline's schematic: the plane, the body, the forces.

use super::InclineSpec;
use crate::report::format::sig;

/// A triangle-and-ball drawing of the problem with β, g and the contact forces.
pub(super) fn schematic(spec: &InclineSpec) -> String {
    let beta = spec.angle();
    let (w, h) = (440.0, 300.0);
    let (x0, y0) = (40.0, 260.0);
    let run = 340.0;
    let (x1, y1) = (x0 + run, y0);
    let (x2, y2) = (x0, y0 - run * beta.tan().min(0.62));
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
        let label = match label.split_once('_') {
            Some((a, b)) => format!(r#"{a}<tspan font-size="11" dy="4">{b}</tspan>"#),
            None => label.to_string(),
        };
        format!(
            r#"<line x1="{x:.1}" y1="{y:.1}" x2="{ex:.1}" y2="{ey:.1}" stroke="{colour}" stroke-width="2.2" marker-end="url(#head-{colour_id})"/><text x="{lx:.1}" y="{ly:.1}" fill="{colour}" font-size="15" font-style="italic">{label}</text>"#,
            colour_id = colour.trim_start_matches('#')
        )
    };
    let arc_r = 58.0;
    let (ax, ay) = (x1 - arc_r, y1);
    let (bx, by) = (x1 - arc_r * drawn_beta.cos(), y1 - arc_r * drawn_beta.sin());
    let mut svg = format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w} {h}" role="img" aria-label="A {shape} on a plane inclined at β">
<defs>{heads}</defs>
<polygon points="{x0},{y0} {x1},{y1} {x2:.1},{y2:.1}" fill="#eef1f5" stroke="#333" stroke-width="1.5"/>
<path d="M {ax:.1} {ay:.1} A {arc_r} {arc_r} 0 0 1 {bx:.1} {by:.1}" fill="none" stroke="#333"/>
<text x="{tx:.1}" y="{ty:.1}" font-size="15" font-style="italic">β = {beta_deg}°</text>
<circle cx="{cx:.1}" cy="{cy:.1}" r="{r}" fill="#dfe8f3" stroke="#1d3b5a" stroke-width="1.8"/>
<line x1="{cx:.1}" y1="{cy:.1}" x2="{rx:.1}" y2="{ry:.1}" stroke="#1d3b5a" stroke-dasharray="3 3"/>
<text x="{rlx:.1}" y="{rly:.1}" font-size="13" font-style="italic" fill="#1d3b5a">r</text>
<circle cx="{cx:.1}" cy="{cy:.1}" r="2.5" fill="#1d3b5a"/>
"##,
        shape = spec.shape.name(),
        heads = ["333333", "b3261e", "0b5fa5", "1f7a3a"]
            .iter()
            .map(|c| format!(
                r##"<marker id="head-{c}" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" orient="auto-start-reverse"><path d="M 0 0 L 10 5 L 0 10 z" fill="#{c}"/></marker>"##
            ))
            .collect::<String>(),
        tx = x1 - arc_r - 78.0,
        ty = y1 - 10.0,
        beta_deg = sig(spec.angle_deg, 4),
        rx = cx - r * 0.94,
        ry = cy - r * 0.34,
        rlx = cx - r * 0.55,
        rly = cy - r * 0.3,
    );
    // Gravity, straight down from the centre.
    svg.push_str(&arrow(
        cx,
        cy,
        cx,
        cy + 70.0,
        "#333333",
        "Mg",
        cx + 6.0,
        cy + 66.0,
    ));
    // Normal force at the contact, along the outward normal.
    svg.push_str(&arrow(
        px,
        py,
        px + nx * 62.0,
        py + ny * 62.0,
        "#0b5fa5",
        "f_n",
        px + nx * 62.0 + 8.0,
        py + ny * 62.0 + 4.0,
    ));
    // Friction at the contact, up the slope.
    svg.push_str(&arrow(
        px,
        py,
        px - ux * 60.0,
        py - uy * 60.0,
        "#b3261e",
        "f_s",
        px - ux * 60.0 - 24.0,
        py - uy * 60.0 - 6.0,
    ));
    // Rolling sense and downhill direction.
    svg.push_str(&arrow(
        cx + ux * (r + 18.0) + nx * 10.0,
        cy + uy * (r + 18.0) + ny * 10.0,
        cx + ux * (r + 70.0) + nx * 10.0,
        cy + uy * (r + 70.0) + ny * 10.0,
        "#1f7a3a",
        "v",
        cx + ux * (r + 74.0) + nx * 10.0,
        cy + uy * (r + 74.0) + ny * 10.0 + 4.0,
    ));
    svg.push_str(&format!(
        r##"<path d="M {a1x:.1} {a1y:.1} A {rr:.1} {rr:.1} 0 0 1 {a2x:.1} {a2y:.1}" fill="none" stroke="#1f7a3a" stroke-width="1.8" marker-end="url(#head-1f7a3a)"/><text x="{tlx:.1}" y="{tly:.1}" fill="#1f7a3a" font-size="15" font-style="italic">θ̇</text>"##,
        rr = r + 9.0,
        a1x = cx - (r + 9.0) * 0.5,
        a1y = cy - (r + 9.0) * 0.866,
        a2x = cx + (r + 9.0) * 0.5,
        a2y = cy - (r + 9.0) * 0.866,
        tlx = cx - 6.0,
        tly = cy - r - 16.0,
    ));
    svg.push_str("</svg>");
    svg
}
