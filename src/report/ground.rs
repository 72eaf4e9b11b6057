//! What a rover's ground grid says, for reports, the panel and the log:
//! the drivable share, the blocked cells by reason, the components.

use serde::{Deserialize, Serialize};

use bto_core::world::GroundGrid;
use bto_core::world::ground::GroundStats;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundReport {
    /// Cell size, m.
    pub cell_m: f64,
    pub cells: usize,
    /// The share of all cells the planner may use.
    pub drivable_fraction: f64,
    /// The share of the street area (cells with ground returns, not under a
    /// roof) the planner may use.
    pub street_drivable_fraction: f64,
    /// Blocked cells (before the rover's width widens them), by reason.
    pub blocked: BlockedCells,
    /// Cells whose ground was interpolated (hidden, or a narrow hole).
    pub filled_cells: usize,
    /// Connected drivable components.
    pub components: usize,
    /// The cloud had no ground class: the ground came from the filter.
    pub ground_filtered: bool,
    /// What became of each class's returns: ground, obstacle, dropped
    /// (noise) or neither (class null: the cloud has no classes).
    #[serde(default)]
    pub classes: Vec<bto_core::world::ground::ClassRoles>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockedCells {
    pub building: usize,
    pub obstacle: usize,
    pub water: usize,
    pub no_ground: usize,
    pub step: usize,
    pub steep: usize,
    pub rough: usize,
}

impl GroundReport {
    pub fn of(g: &GroundGrid) -> Self {
        let s = &g.stats;
        GroundReport {
            cell_m: g.cell,
            cells: s.cells,
            drivable_fraction: g.drivable_fraction(),
            street_drivable_fraction: g.street_drivable_fraction(),
            blocked: BlockedCells {
                building: s.building,
                obstacle: s.obstacle,
                water: s.water,
                no_ground: s.no_data,
                step: s.step,
                steep: s.slope,
                rough: s.rough,
            },
            filled_cells: s.filled,
            components: s.components,
            ground_filtered: g.ground_filtered,
            classes: g.classes.clone(),
        }
    }
}

/// One line per class: "class 12 (overlap): 5 120 ground, 3 obstacle, …".
pub fn class_lines(g: &GroundGrid) -> Vec<String> {
    g.classes
        .iter()
        .map(|c| {
            let name = c.class.map_or("no class".to_string(), |k| format!("class {k:>3} {:<18}", class_name(k)));
            format!(
                "{name} {:>9} ground {:>9} obstacle {:>9} dropped {:>9} neither",
                c.ground, c.obstacle, c.dropped, c.other
            )
        })
        .collect()
}

/// The ASPRS name of a LAS class (1.4's table; 12 as ≤ 1.3 uses it).
fn class_name(k: u8) -> &'static str {
    match k {
        0 => "(never classified)",
        1 => "(unclassified)",
        2 => "(ground)",
        3 => "(low vegetation)",
        4 => "(medium veg.)",
        5 => "(high vegetation)",
        6 => "(building)",
        7 => "(low noise)",
        9 => "(water)",
        10 => "(rail)",
        11 => "(road surface)",
        12 => "(overlap)",
        17 => "(bridge deck)",
        18 => "(high noise)",
        26 => "(bridge, AHN)",
        _ => "",
    }
}

/// "blocked cells: 3 buildings, 12 obstacles, …" (the reasons present).
pub fn blocked_summary(s: &GroundStats) -> String {
    use bto_core::world::ground::Blocked;
    let what = |b: Blocked| match b {
        Blocked::Building => "under roofs",
        Blocked::Obstacle => "obstacles",
        Blocked::Water => "water",
        Blocked::NoGround => "without ground",
        Blocked::Step => "steps (kerbs)",
        Blocked::Steep => "too steep",
        Blocked::Rough => "too rough",
    };
    let parts: Vec<String> =
        s.by_reason().iter().filter(|(_, n)| *n > 0).map(|(b, n)| format!("{n} {}", what(*b))).collect();
    if parts.is_empty() { "no blocked cells".into() } else { format!("blocked cells: {}", parts.join(", ")) }
}

/// One line for the log and the command line.
pub fn describe(g: &GroundGrid) -> String {
    format!(
        "ground grid {:.2} m: {:.0} % drivable, {:.0} % of the street area; {}; {} drivable component{}{}",
        g.cell,
        100.0 * g.drivable_fraction(),
        100.0 * g.street_drivable_fraction(),
        blocked_summary(&g.stats),
        g.stats.components,
        if g.stats.components == 1 { "" } else { "s" },
        if g.ground_filtered { " (no ground class: ground from the filter)" } else { "" }
    )
}
