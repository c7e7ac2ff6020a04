//! A readable listing of a grammar's rules, like the paper's Figure 4a.

use std::fmt::Write;

use super::model::{Grammar, LabelKind};

/// Rules indented from the axiom down, each right-hand label with its cardinality
/// distribution; then counts of attributes.
pub fn render(g: &Grammar) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "grammar {} (scene type {:?}, {} training scenes)", g.id, g.name(g.axiom), g.trained_on.len());
    let mut seen = vec![false; g.labels.len()];
    tree(g, g.axiom, 0, &mut seen, &mut out);
    let kinds = |k: LabelKind| g.labels.iter().filter(|l| l.kind == k).count();
    let _ = writeln!(
        out,
        "\n{} labels: {} groups, {} objects, {} part labels; {} rules; {} spatial attributes ({} exemplar pairs)",
        g.labels.len(),
        kinds(LabelKind::Group),
        kinds(LabelKind::Object),
        kinds(LabelKind::Part),
        g.rules.iter().flatten().count(),
        g.spatial.len(),
        g.spatial.iter().map(|s| s.exemplars.len()).sum::<usize>()
    );
    let _ = match &g.null {
        Some(n) => writeln!(
            out,
            "unknown: null model of {} objects, clutter mixture of {} components over {} objects annotated unknown, threshold {:.2} nats ({:.1} % of held-out in-vocabulary area below it)",
            n.geometry.count,
            n.clutter.components.len(),
            n.clutter.components.iter().map(|c| c.1.count).sum::<usize>(),
            n.threshold,
            100.0 * n.held_out_false_unknown
        ),
        None => writeln!(out, "unknown: no null model (a grammar from before it): nothing is left unknown"),
    };
    let _ = match &g.calibration {
        Some(c) => writeln!(
            out,
            "confidence: calibrated on {} object and {} group nodes of held-out training scenes, temperatures {:.3} and {:.3} nats",
            c.objects, c.groups, c.object_temperature, c.group_temperature
        ),
        None => writeln!(out, "confidence: not calibrated (temperature 1)"),
    };
    out
}

fn tree(g: &Grammar, l: usize, depth: usize, seen: &mut [bool], out: &mut String) {
    let indent = "  ".repeat(depth);
    let Some(rule) = &g.rules[l] else { return };
    let first = !seen[l];
    seen[l] = true;
    let nt =
        if g.labels[l].kind == LabelKind::Object { format!(", P(split into parts) = {:.2}", rule.p_nt) } else { String::new() };
    let _ = writeln!(out, "{indent}{} → ({} instances{nt})", g.name(l), rule.instances);
    if !first {
        let _ = writeln!(out, "{indent}  (as above)");
        return;
    }
    for (i, &c) in rule.rhs.iter().enumerate() {
        let p = rule.log_card[i].map(f64::exp);
        let _ = writeln!(
            out,
            "{indent}  {:<24} P(n=0,1,2,3,4+) = {:.2} {:.2} {:.2} {:.2} {:.2}",
            g.name(c),
            p[0],
            p[1],
            p[2],
            p[3],
            p[4]
        );
    }
    for &c in &rule.rhs {
        if g.rules[c].is_some() && g.labels[c].kind != LabelKind::Part {
            tree(g, c, depth + 1, seen, out);
        }
    }
}
