//! The headless app's fixed-step loop: Bevy's `run_fixed_main_schedule`
//! without its per-step bookkeeping.
//!
//! Bevy runs every fixed step as the `FixedMain` schedule, which looks up,
//! takes out, runs and puts back each of the five fixed schedules (three
//! of them absent here) — about 1.5 µs per step on this machine, a sixth
//! of a quadrotor step once the physics and the controller are lean. This
//! loop takes the fixed schedules out once per frame and runs them in
//! `FixedMainScheduleOrder` for every step the frame's time allows, with
//! `Time` set to the fixed clock as Bevy does: the same systems, in the
//! same order, at the same times.

use bevy::app::{FixedMainScheduleOrder, RunFixedMainLoop};
use bevy::ecs::schedule::{Schedule, Schedules};
use bevy::prelude::*;

/// Replace Bevy's fixed-step driver with [`run_fixed_steps`].
pub fn install(app: &mut App) {
    let mut schedule = Schedule::new(RunFixedMainLoop);
    schedule.add_systems(run_fixed_steps);
    app.world_mut().resource_mut::<Schedules>().insert(schedule);
}

/// Every fixed step the frame's virtual time allows.
pub fn run_fixed_steps(world: &mut World) {
    let delta = world.resource::<Time<Virtual>>().delta();
    world.resource_mut::<Time<Fixed>>().accumulate_overstep(delta);
    let labels = world.resource::<FixedMainScheduleOrder>().labels.clone();
    let mut schedules: Vec<Schedule> = {
        let mut all = world.resource_mut::<Schedules>();
        labels.iter().filter_map(|l| all.remove(*l)).collect()
    };
    while expend(&mut world.resource_mut::<Time<Fixed>>()) {
        *world.resource_mut::<Time>() = world.resource::<Time<Fixed>>().as_generic();
        for s in &mut schedules {
            s.run(world);
        }
    }
    let mut all = world.resource_mut::<Schedules>();
    for s in schedules {
        all.insert(s);
    }
    *world.resource_mut::<Time>() = world.resource::<Time<Virtual>>().as_generic();
}

/// One step's time out of the overstep, as `Time<Fixed>::expend` (private
/// to Bevy) does.
fn expend(time: &mut Time<Fixed>) -> bool {
    let step = time.timestep();
    if time.overstep() < step {
        return false;
    }
    time.discard_overstep(step);
    time.advance_by(step);
    true
}
