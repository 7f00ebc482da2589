//! A network search's plots: the combined front coloured by network and
//! the hypervolume per network as a ranked bar chart.

use plotters::style::RGBColor;

use super::{Search, NAMED_NETWORKS, RANKED_BARS};
use crate::files::FileSet;
use crate::opt::OptError;
use crate::report::plots::{grouped_scatter, ranked_bars, PointGroup};
use crate::studies::optimize::objective_labels;

/// combined_pareto.png and hypervolume.png.
pub(super) fn search_plots(set: &mut FileSet, search: &Search) -> Result<(), OptError> {
    let (record, nets, states) = search.parts();
    let (front, ranked, leading, gens) = (search.front, search.ranked, search.leading, search.gens);
    // From the record, which a merge has too.
    let mc = record.identity()?.monte_carlo;
    let names = objective_labels(
        search.combined.goals.objectives(),
        mc.is_statistical()
            .then_some((mc.roads, !mc.perturb.is_empty())),
    );
    let mut groups = vec![PointGroup {
        label: "other networks".into(),
        color: RGBColor(175, 175, 175),
        errors: Vec::new(),
        points: front
            .iter()
            .filter(|(k, _)| !leading.contains(k))
            .map(|(_, i)| i.f.clone())
            .collect(),
    }];
    for (c, &k) in leading.iter().enumerate() {
        let net = &nets[k];
        let label = match &net.preset {
            Some(p) => format!("{} ({p})", net.expression),
            None => net.expression.clone(),
        };
        groups.push(PointGroup {
            label,
            color: crate::report::plots::PALETTE[[0, 1, 2, 3, 4, 5, 6, 8][c % NAMED_NETWORKS]],
            errors: Vec::new(),
            points: front
                .iter()
                .filter(|(n, _)| *n == k)
                .map(|(_, i)| i.f.clone())
                .collect(),
        });
    }
    if groups[0].points.is_empty() {
        groups.remove(0);
    }
    let reference = states.first().map(|s| s.reference_point.clone());
    let title = format!(
        "combined feasible front of {} networks ({} points), generation {}",
        nets.len(),
        front.len(),
        gens
    );
    let knee = search.combined.knee.map(|k| front[k].1.f.clone());
    set.drawn("combined_pareto.png", |p| {
        grouped_scatter(
            p,
            &title,
            &names,
            &groups,
            reference.as_deref(),
            knee.as_deref(),
        )
    })?;
    let bars: Vec<(String, f64, bool)> = ranked
        .iter()
        .take(RANKED_BARS)
        .map(|r| {
            let net = &nets[r.index];
            let label = match &net.preset {
                Some(p) => format!("{} ({p})", net.expression),
                None => net.expression.clone(),
            };
            (
                label,
                100.0 * r.hypervolume_share.unwrap_or(0.0),
                net.preset.is_some(),
            )
        })
        .collect();
    let title = format!(
        "hypervolume against passive, the best {} of {} networks (presets in red)",
        bars.len(),
        nets.len()
    );
    set.drawn("hypervolume.png", |p| {
        ranked_bars(
            p,
            &title,
            "hypervolume of the feasible front, % of the passive box",
            &bars,
        )
    })?;

    Ok(())
}
