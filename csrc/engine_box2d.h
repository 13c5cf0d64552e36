// The box2d engine's Box2D world, shared with tests/bench/box2d_replay.c, which steps the same
// world through b2World_Step alone to measure Box2D's own thread scaling.
#pragma once

#include "flow.h"
#include "params.h"
#include "particles.h"
#include "tasks.h"

#include <box2d/types.h>

#include <stdint.h>

// The wall and one disk per particle (bodies[i], user data i), at the state's positions,
// velocities and angles; disks the front has passed (RB_PARTICLE_SWEPT) never sleep, nor does
// any disk under box2d.disable_resting (the engine takes resting disks out itself), and those
// with disabled[i] != 0 are created out of Box2D (disabled NULL: none). tasks says how Box2D
// runs its tasks (workerCount, enqueueTask, finishTask, userTaskContext); the rest of the
// world definition is the engine's.
b2WorldId rb_box2d_world_create( const rbParams* params, const rbParticles* initial, const uint8_t* disabled,
								 const b2WorldDef* tasks, b2BodyId* bodies );

// The force [k] and linear damping [1/tau] the engine gives a disk of mass m at (x, y) under the
// attraction (fx, fy) before a step of sub-step h (the drag as damping, see engine_box2d.c).
void rb_box2d_drive( const rbFlowState* flow, double h, double x, double y, double mass, double fx, double fy,
					 b2Vec2* force, float* damping );

// Box2D's sub-steps in a step of dt [tau].
int rb_box2d_substep_count( const rbParams* params, double dt );
