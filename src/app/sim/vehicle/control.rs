//! Starting a simulation, and the controllers that run every physics step.

use std::sync::Arc;

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;
use bevy_rapier3d::rapier::control::{DynamicRayCastVehicleController, WheelTuning};
use bevy_rapier3d::rapier::prelude::QueryFilter as RapierFilter;
use bto_core::vehicle::estimation::Estimator;
use bto_core::vehicle::wind::Wind;

use bto_core::vehicle::{
    Motors, PurePursuit, QuadState, Se3Controller, SpeedPi, Trajectory, VehicleKind, quadrotor::world_forces,
};
use bto_core::{Point, StageName};

use super::brain::{QuadBrain, RoverBrain};
use super::colliders::{StaticWorld, spawn_obstacles};
use super::monitor::MonitorState;
use super::obstacles::spawn_scenario_obstacles;
use super::replanning::Replanner;
use super::sensing::Perception;
use super::state::{
    CampaignRun, Flight, Mission, MissionError, PHYSICS_HZ, RecordScans, ResetSimulation, Route, SimEntity, SimState,
    SimStatus, SimulateRequest, VehicleBody,
};
use crate::app::frame::{from_bevy_quat, from_bevy_vec, to_bevy, to_bevy_quat, to_bevy_vec};
use crate::app::sim::planning::{PlanOutcome, PlanState, PlanStatus};
use crate::app::sim::scenario::ActiveScenario;
use crate::mission::scenario::Scenario;

/// Start a simulation whenever a new plan is done and the scenario asks;
/// stop one whose plan is gone (a refused plan leaves none on screen, so
/// no vehicle flies it either).
pub fn auto_simulate(
    plan: Res<PlanState>,
    scenario: Res<ActiveScenario>,
    sim: Res<SimState>,
    mut requests: MessageWriter<SimulateRequest>,
    mut resets: MessageWriter<ResetSimulation>,
) {
    if sim.mission.is_some() && plan.outcome.is_none() {
        resets.write(ResetSimulation);
        return;
    }
    if plan.status == PlanStatus::Done
        && !same_plan(plan.outcome.as_ref(), sim.plan.as_ref())
        && scenario.simulate_on_plan
        && scenario.vehicle.kind != VehicleKind::None
    {
        requests.write(SimulateRequest);
    }
}

/// The same plan (not an equal one: each search makes its own).
fn same_plan(a: Option<&Arc<PlanOutcome>>, b: Option<&Arc<PlanOutcome>>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => Arc::ptr_eq(a, b),
        (None, None) => true,
        _ => false,
    }
}

/// Build the mission from the latest plan and spawn the vehicle and its
/// world; or tear everything down.
#[allow(clippy::too_many_arguments)]
pub fn start_or_reset(
    mut commands: Commands,
    mut requests: MessageReader<SimulateRequest>,
    mut resets: MessageReader<ResetSimulation>,
    plan: Res<PlanState>,
    scenario: Res<ActiveScenario>,
    run: Res<CampaignRun>,
    record: Res<RecordScans>,
    mut sim: ResMut<SimState>,
    mut flight: ResMut<Flight>,
    mut route: ResMut<Route>,
    mut world: ResMut<StaticWorld>,
    old: Query<Entity, With<SimEntity>>,
    physics: Query<(Entity, &RapierContextSimulation)>,
) {
    let start = requests.read().count() > 0;
    let reset = resets.read().count() > 0;
    if !(start || reset) {
        return;
    }
    for e in &old {
        commands.entity(e).despawn();
    }
    fresh_physics(&mut commands, &physics);
    *sim = SimState { plan: plan.outcome.clone(), ..Default::default() };
    *flight = Flight::default();
    *route = Route::default();
    if !start {
        return;
    }
    match mission(&plan, &scenario, &run) {
        Ok(m) => {
            let m = Arc::new(m);
            let grid = spawn_obstacles(&mut commands, &mut world, &m);
            sim.sweep = super::colliders::planning_sweep(&mut world, &m);
            spawn_scenario_obstacles(&mut commands, &m);
            let body = spawn_vehicle(&mut commands, &m);
            if let (Some(body), Some(p)) = (body, Perception::new(&m, grid, record.0)) {
                commands.entity(body).insert((p, Replanner::default()));
            }
            route.course = Some(bto_core::vehicle::replan::Course::new(m.trajectory.clone()));
            info!(
                "simulating a {} along {:.1} m, {:.1} s at up to {:.1} m/s",
                m.kind.name(),
                m.trajectory.length(),
                m.trajectory.duration(),
                m.trajectory.limits.max_speed
            );
            sim.mission = Some(m);
            sim.status = SimStatus::Running;
        }
        Err(e) => {
            warn!("cannot simulate: {e}");
            sim.status = SimStatus::Failed(e);
        }
    }
}

/// Every simulation starts in an empty physics world, as if the app were
/// new: rapier's sets, broad and narrow phase and islands replaced (with
/// the same integration parameters), so that no earlier run's handles or
/// pair order can change this one's results.
fn fresh_physics(commands: &mut Commands, physics: &Query<(Entity, &RapierContextSimulation)>) {
    for (e, old) in physics {
        let mut fresh = RapierContextSimulation::default();
        fresh.integration_parameters = old.integration_parameters;
        commands.entity(e).insert((
            fresh,
            RapierContextColliders::default(),
            RapierRigidBodySet::default(),
            RapierContextJoints::default(),
            SimulationToRenderTime::default(),
        ));
    }
}

fn mission(plan: &PlanState, scenario: &Scenario, run: &CampaignRun) -> Result<Mission, MissionError> {
    let kind = scenario.vehicle.kind;
    if scenario.is_map2d() {
        return Err(MissionError::Map2d);
    }
    if kind == VehicleKind::None {
        return Err(MissionError::NoVehicle);
    }
    let outcome = plan.outcome.as_ref().filter(|_| plan.status == PlanStatus::Done).ok_or(MissionError::NoPlan)?;
    let stage = outcome.result.stage(StageName::Smoothed).ok_or(MissionError::NoSmoothedPath)?;
    let mut limits = scenario.limits();
    let caps = outcome.speeds.as_deref().unwrap_or(&[]);
    // A mission's own speeds, as its speed changes give them.
    if let Some(top) = caps.iter().copied().filter(|s| s.is_finite()).reduce(f64::max) {
        limits.max_speed = top;
    }
    let trajectory = Trajectory::with_segment_speeds(&stage.points, limits, caps)?;
    let v = &scenario.vehicle;
    let sensor = crate::mission::settings::sensor(scenario).map_err(MissionError::Setting)?;
    let obstacles = Arc::new(crate::mission::settings::obstacle_shapes(scenario, &outcome.cloud));
    let known = crate::mission::settings::known_obstacles(scenario, &outcome.scene, &outcome.cloud).map(Arc::new);
    let body_radius = match kind {
        VehicleKind::Rover => v.rover.half_width(),
        _ => v.quadrotor.radius(),
    };
    Ok(Mission {
        kind,
        vehicle: run.vehicle.clone().unwrap_or_else(|| v.clone()),
        nominal: v.clone(),
        goal: trajectory.end(),
        trajectory,
        scene: outcome.scene.clone(),
        ground: outcome.ground.clone(),
        cloud: outcome.cloud.clone(),
        expect: scenario.expect,
        body_radius,
        wind: crate::mission::settings::wind(scenario),
        estimation: crate::mission::settings::estimation(scenario),
        draws: (run.seed.unwrap_or(scenario.params.seed), run.run),
        obstacles,
        sensor,
        replan: scenario.replan,
        params: outcome.params.clone(),
        limits,
        known,
    })
}

fn spawn_vehicle(commands: &mut Commands, m: &Mission) -> Option<Entity> {
    let start = m.trajectory.sample(0.0);
    let v = &m.vehicle;
    match m.kind {
        VehicleKind::Quadrotor => {
            let q = &v.quadrotor;
            let controller = Se3Controller::new(m.nominal.quadrotor, m.nominal.gains);
            let hover = controller.hover_rotor_speed();
            // Level, at rest, facing along the path; inertia in Bevy's body
            // axes (x forward, y up, z right): (Jxx, Jzz, Jyy).
            let rot = to_bevy_quat(&nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, start.yaw));
            let r = q.radius() as f32;
            let e = commands.spawn((
                SimEntity,
                VehicleBody,
                MonitorState::default(),
                QuadBrain {
                    controller,
                    motors: Motors::at(hover),
                    command: [hover; 4],
                    wind: m.wind.clone().map(|p| Wind::new(p, m.draws.0, m.draws.1)),
                    air: nalgebra::Vector3::zeros(),
                    estimator: m.estimation.map(|p| Estimator::new(p, m.draws.0, m.draws.1)),
                    actual: *q,
                    actual_mixer: bto_core::vehicle::Mixer::new(q),
                },
                RigidBody::Dynamic,
                Transform::from_translation(to_bevy(&start.position)).with_rotation(rot),
                Visibility::default(),
                Velocity::zero(),
                Collider::cuboid(r, 0.06, r),
                ColliderMassProperties::MassProperties(MassProperties {
                    local_center_of_mass: Vec3::ZERO,
                    mass: q.mass as f32,
                    principal_inertia_local_frame: Quat::IDENTITY,
                    principal_inertia: Vec3::new(q.inertia[0] as f32, q.inertia[2] as f32, q.inertia[1] as f32),
                }),
                Damping { linear_damping: 0.0, angular_damping: 0.0 },
                Sleeping::disabled(),
                ActiveEvents::COLLISION_EVENTS,
            ));
            Some(e.id())
        }
        VehicleKind::Rover => {
            let p = &v.rover;
            let ground =
                m.ground.as_ref().map_or(start.position.z, |g| g.ground_at(start.position.x, start.position.y));
            let lift = p.chassis_height / 2.0 + p.suspension_rest + p.wheel_radius + 0.02;
            let at = Point::new(start.position.x, start.position.y, ground + lift);
            let rot = to_bevy_quat(&nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, start.yaw));
            let pursuit = PurePursuit::new(m.trajectory.points(), v.pursuit.lookahead_gain, v.pursuit.lookahead_min);
            let e = commands.spawn((
                SimEntity,
                VehicleBody,
                MonitorState::default(),
                RoverBrain {
                    pursuit,
                    speed: SpeedPi::new(v.pursuit.speed_kp, v.pursuit.speed_ki),
                    vehicle: None,
                    steer: 0.0,
                    engine: 0.0,
                    brake: 0.0,
                    progress: 0.0,
                    speed_now: 0.0,
                    piece: 1,
                },
                RigidBody::Dynamic,
                Transform::from_translation(to_bevy(&at)).with_rotation(rot),
                Visibility::default(),
                Velocity::zero(),
                Collider::cuboid((p.length / 2.0) as f32, (p.chassis_height / 2.0) as f32, (p.width / 2.0) as f32),
                ColliderMassProperties::Mass(p.mass as f32),
                Sleeping::disabled(),
                ActiveEvents::COLLISION_EVENTS,
            ));
            Some(e.id())
        }
        VehicleKind::None => None,
    }
}

/// The quadrotor's state in the core's ENU frame.
pub fn quad_state(t: &Transform, v: &Velocity) -> QuadState {
    let attitude = from_bevy_quat(t.rotation);
    let omega_world = from_bevy_vec(v.angular);
    QuadState {
        position: from_bevy_vec(t.translation),
        velocity: from_bevy_vec(v.linear),
        body_rates: attitude.inverse() * omega_world,
        attitude,
    }
}

/// SE(3) control → mixer → motor lag → world-frame force and torque, set
/// on the rapier body directly (as bevy_rapier applies an `ExternalForce`,
/// without its system that looks for changed components every step).
pub fn quad_control(
    sim: Res<SimState>,
    flight: Res<Flight>,
    route: Res<Route>,
    mut context: WriteRapierContext,
    mut q: Query<(&Transform, &Velocity, &mut QuadBrain, &RapierRigidBodyHandle)>,
) {
    // Runs on after the verdict: the quadrotor holds its hover at the goal.
    let Some(m) = &sim.mission else { return };
    let Ok(mut ctx) = context.single_mut() else { return };
    let dt = 1.0 / PHYSICS_HZ;
    for (t, v, mut brain, handle) in &mut q {
        let state = quad_state(t, v);
        let reference = match &route.course {
            Some(c) => c.sample(flight.time()),
            None => m.trajectory.sample(flight.time()),
        };
        // The controller reads the estimate; the physics is the truth's.
        let seen = match brain.estimator.as_mut() {
            Some(e) => e.estimate(&state, flight.time(), dt),
            None => state,
        };
        let cmd = brain.controller.update(&seen, &reference);
        brain.command = cmd.rotor_speeds;
        let brain = &mut *brain;
        // The physics: the vehicle's true parameters.
        let params = brain.actual;
        brain.motors.step(&cmd.rotor_speeds, &params, dt);
        if let Some(w) = brain.wind.as_mut() {
            let height = state.position.z - m.scene.surface.ground_at(state.position.x, state.position.y);
            brain.air = w.step(flight.time(), height, &state.velocity, dt);
        }
        let (f, tau) = world_forces(&params, &brain.actual_mixer, &state, &brain.motors.speed, &brain.air);
        if let Some(rb) = ctx.rigidbody_set.bodies.get_mut(handle.0) {
            rb.reset_forces(true);
            rb.reset_torques(true);
            rb.add_force(to_bevy_vec(&f), true);
            rb.add_torque(to_bevy_vec(&tau), true);
        }
    }
}

/// Pure pursuit and PI speed control (by progress along the path).
pub fn rover_steer(sim: Res<SimState>, route: Res<Route>, mut q: Query<(&Transform, &Velocity, &mut RoverBrain)>) {
    let Some(m) = &sim.mission else { return };
    let dt = 1.0 / PHYSICS_HZ;
    let p = &m.vehicle.rover;
    let Some(course) = &route.course else { return };
    let piece = course.current();
    let trajectory = &piece.trajectory;
    for (t, v, mut brain) in &mut q {
        if brain.piece != course.pieces().len() {
            // A replan took over: follow its path from here.
            let pp = &m.nominal.pursuit;
            brain.pursuit = PurePursuit::new(trajectory.points(), pp.lookahead_gain, pp.lookahead_min);
            brain.piece = course.pieces().len();
        }
        if sim.status != SimStatus::Running {
            brain.engine = 0.0;
            brain.brake = p.max_brake;
            continue;
        }
        let pos = from_bevy_vec(t.translation);
        let forward = from_bevy_vec(t.rotation * Vec3::X);
        let yaw = forward.y.atan2(forward.x);
        let speed = from_bevy_vec(v.linear).dot(&forward);
        // Pure pursuit is referenced to the rear axle.
        let rear = pos - forward * (p.wheelbase / 2.0);
        let out = brain.pursuit.steer([rear.x, rear.y], yaw, speed.max(0.0), p.wheelbase, p.max_steer());
        let to_goal = (m.goal - pos).xy().norm();
        let left = trajectory.length() - out.s;
        brain.progress = out.s;
        brain.speed_now = speed.max(0.0);
        let target = if to_goal < 0.15 * m.expect.goal_tolerance.min(1.0) || left < 0.05 || piece.brake.is_some() {
            0.0
        } else {
            // Creep over the last metres, where the profile brakes to rest.
            trajectory.speed_at_s(out.s + 0.2).max(0.25f64.min(to_goal))
        };
        let ff = p.mass * 0.1 * target; // rolling losses
        let u = brain.speed.update(target, speed, ff, dt, 2.0 * p.max_engine_force, 4.0 * p.max_brake);
        brain.steer = out.steer;
        if target == 0.0 {
            brain.engine = 0.0;
            brain.brake = p.max_brake;
        } else if u >= 0.0 {
            brain.engine = u / 2.0; // two driven wheels
            brain.brake = 0.0;
        } else {
            brain.engine = 0.0;
            brain.brake = (-u / 4.0).min(p.max_brake);
        }
    }
}

/// The ray-cast vehicle: suspension, tyre friction, engine and brake, on
/// the rapier context directly (bevy_rapier has no component for it).
pub fn rover_wheels(
    sim: Res<SimState>,
    mut context: WriteRapierContext,
    mut q: Query<(&RapierRigidBodyHandle, &mut RoverBrain)>,
) {
    let Some(m) = &sim.mission else { return };
    let Ok(mut ctx) = context.single_mut() else { return };
    let p = &m.vehicle.rover;
    for (handle, mut brain) in &mut q {
        let brain = &mut *brain;
        let vehicle = brain.vehicle.get_or_insert_with(|| build_vehicle(handle.0, p));
        for (i, w) in vehicle.wheels_mut().iter_mut().enumerate() {
            let front = i < 2;
            w.steering = if front { brain.steer as f32 } else { 0.0 };
            w.engine_force = if front { 0.0 } else { brain.engine as f32 };
            // rapier's brake is the largest rolling-friction impulse per step.
            w.brake = (brain.brake / PHYSICS_HZ) as f32;
        }
        let dt = ctx.simulation.integration_parameters.dt;
        let sim_ctx = &mut *ctx.simulation;
        let filter = RapierFilter::exclude_dynamic().exclude_rigid_body(handle.0);
        let queries = sim_ctx.broad_phase.as_query_pipeline_mut(
            sim_ctx.narrow_phase.query_dispatcher(),
            &mut ctx.rigidbody_set.bodies,
            &mut ctx.colliders.colliders,
            filter,
        );
        vehicle.update_vehicle(dt, queries);
    }
}

fn build_vehicle(
    handle: bevy_rapier3d::rapier::prelude::RigidBodyHandle,
    p: &bto_core::vehicle::RoverParams,
) -> DynamicRayCastVehicleController {
    let mut v = DynamicRayCastVehicleController::new(handle);
    let tuning = WheelTuning {
        suspension_stiffness: p.suspension_stiffness as f32,
        suspension_damping: p.suspension_damping as f32,
        suspension_compression: p.suspension_damping as f32 * 0.8,
        friction_slip: p.friction_slip as f32,
        max_suspension_travel: (p.suspension_rest * 0.8) as f32,
        ..WheelTuning::default()
    };
    let (hx, hz) = ((p.wheelbase / 2.0) as f32, (p.width / 2.0) as f32);
    let y = -(p.chassis_height / 2.0) as f32;
    // Front left, front right, rear left, rear right (Bevy body axes:
    // x forward, y up, z right).
    for pos in [Vec3::new(hx, y, -hz), Vec3::new(hx, y, hz), Vec3::new(-hx, y, -hz), Vec3::new(-hx, y, hz)] {
        v.add_wheel(pos, -Vec3::Y, Vec3::Z, p.suspension_rest as f32, p.wheel_radius as f32, &tuning);
    }
    v
}
