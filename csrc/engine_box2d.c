// The box2d engine: Box2D v3 resolves the hard-disk contacts and the wall; raftbox adds the
// attraction, the drag and the surfactant flow to every awake body before each world step.
//
// Drag. Box2D integrates each sub-step h as v' = v / (1 + h gamma) + h f / m, with gamma the
// body's linear damping. With gamma = c / m and the applied force f = (F + c u) / (1 + h gamma)
// this is exactly the backward-Euler drag update of forces.h,
//   v' = (v + h (F + c u) / m) / (1 + h c / m),
// so a free disk relaxes onto u + F / c whatever c h / m (F: attraction, u: fluid velocity).
//
// Sleep. Resting islands sleep and Box2D ignores forces on sleepers. Once the front has passed
// a disk the fluid keeps moving under it for the rest of the run, so its sleep is disabled for
// good: its relaxation time m / c (8 tau at t = 170 tau, 19 tau at 1000) exceeds Box2D's time to sleep,
// and a body put back to sleep loses its velocity. A sleeper outside the front is woken when an
// awake disk comes within attraction range.
//
// Resting clusters (box2d.disable_resting). A sleeping island costs Box2D a solver set of its
// own, about 1.3 KB, and on the 1400 d dish some 900 000 far-field islands fall asleep within a
// step or two at t = 1 tau, 1.2 GB at once. So under the option Box2D's sleep is off and the
// engine takes resting disks out itself: a disk rests once its centre has moved slower than
// box2d.sleep_velocity for RB_BOX2D_TIME_TO_REST (Box2D's own rule and time to sleep), and every
// RB_BOX2D_DISABLE_INTERVAL steps, or as soon as 1% of the disks have come to rest, each cluster
// (disks linked by gaps within the attraction cutoff) whose disks all rest, and that no other
// disk is within the cutoff of, leaves Box2D (b2Body_Disable). It comes back whole
// (b2Body_Enable) as soon as an awake disk comes within attraction range of any of its disks or
// the front reaches one, the moment a sleeper would be woken: the disks are where they were, at
// rest. Disks that nothing acts on start out (rb_box2d_find_idle). The disks out of Box2D do
// not move, so they have cells of their own, sorted only at the disable pass; the cells sorted
// every step hold the disks in Box2D, a band of the grid's rows.
#include "engine.h"
#include "engine_box2d.h"

#include "cells.h"
#include "flow.h"
#include "forces.h"
#include "tasks.h"

#include <box2d/box2d.h>

#include <assert.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

// The largest step [tau]; run.front_step shortens the early ones (see run.h). Box2D finds new
// contacts once per step, so two disks may close by at most its speculative distance (0.08 d,
// below) in a step. Late in a run the drag is weak and an attracted pair snaps together at up to
// sqrt(2 k range / m_red) = 0.63 d/tau, 0.063 d in 0.1 tau. Measured on default.ini with steps
// up to 0.3 tau: overlaps of 0.02 to 0.047 d in six late frames (median 0.0015 d).
#define RB_BOX2D_DEFAULT_DT 0.1
// Box2D's tolerances scale with its length unit: speculative contact distance 4 x 0.005,
// broad-phase margin 0.1, overlap push-out speed 3 per second. Counting 4 length units per
// "metre" (a disk is 0.25 m to Box2D) gives a speculative distance of 0.08 d, so pairs closing
// within a step are caught before they overlap. Measured on quick.ini (dt 0.1 tau, 8 sub-steps):
// deepest overlap over the run 0.0028 d against 0.056 d with 1 unit per metre, and 1.5 times
// faster than dt 0.05 tau with 4 sub-steps, which reached 0.015 d.
#define RB_BOX2D_LENGTH_UNITS 4.0f
#define RB_BOX2D_MAX_SPEED 100.0	 // [d / tau], far above the front speed, so Box2D never caps it
#define RB_BOX2D_MIN_RANGE 512		 // fewest bodies per block of the force loop
#define RB_BOX2D_WALL_SEGMENT 0.25	 // wall segment length [d]: chords sag by R (pi/n)^2 / 2 < 1e-4 d
#define RB_BOX2D_WALL_SLIP 1e-4	 // [d] the moving wall is placed anew when it is further off its R_w
#define RB_BOX2D_WALL_BODY ( -1 )	 // the user data of the moving wall's bodies (a disk's is its index)
#define RB_BOX2D_DISABLE_INTERVAL 25 // steps between two searches for resting clusters
#define RB_BOX2D_TIME_TO_REST 0.5	 // [tau] below box2d.sleep_velocity this long, a disk rests (Box2D's time to sleep)
// ... or sooner, once this fraction of the disks has come to rest since the last search: on the
// dish most of the far field does so within a step or two, at t = 1 tau.
#define RB_BOX2D_DISABLE_RESTED_FRACTION 0.01

// The engine's own passes of a step, timed apart: their sum is the step's time outside
// b2World_Step, the run's time split's "model forces, cells and wake rules".
typedef enum rbBox2dPhase
{
	RB_BOX2D_PHASE_ATTRACTION, // the pair attraction of the awake disks, then of the woken
	RB_BOX2D_PHASE_DRIVE,	   // the drag and the forces set on Box2D's bodies, the moving wall
	RB_BOX2D_PHASE_CELLS,	   // the cell sort
	RB_BOX2D_PHASE_WAKE,	   // the wake rule: the disks found in range and those the front reaches
	RB_BOX2D_PHASE_MOVES,	   // Box2D's move events read: positions, rest times, the awake list
	RB_BOX2D_PHASE_REST,	   // box2d.disable_resting: the search for resting clusters, their cells
	RB_BOX2D_PHASE_COUNT
} rbBox2dPhase;

static const char* const rb_box2d_phase_names[RB_BOX2D_PHASE_COUNT] = {
	"attraction", "drag and forces set on Box2D", "cells", "wake rule", "move events", "resting clusters",
};

struct rbEngine
{
	rbParams params;
	rbForceDef forces;
	double dt;		   // [tau]

	rbTaskPool* tasks; // the run's threads: Box2D's workers and the model's loops
	b2WorldId world;
	b2BodyId* bodies;

	rbParticles state; // positions from Box2D's move events, the angles as created; velocities filled by read_state
	uint8_t* awake;	   // Box2D's view after the last step, and the disks the step has woken since
	uint8_t* in_range; // the flags of in_range's list while a step wakes disks; zero between steps
	uint8_t* swept;	   // the front has passed it: never sleeps again
	uint8_t* disabled; // out of Box2D (box2d.disable_resting)
	float* rest_time;  // how long the disk's centre has moved slower than box2d.sleep_velocity [tau]
	int* cluster;	   // scratch: the disable pass's clusters, the enabling stack, the newly awake, a sort's list
	long long step_count;
	int came_to_rest; // disks that reached RB_BOX2D_TIME_TO_REST since the last search
	// The awake disks, ascending (the index order is the Hilbert curve's, init.c: neighbours near in
	// memory), as Box2D's move events report them after a step, kept from step to step instead of
	// found by a pass over every disk; a step appends the disks it wakes. Under
	// box2d.disable_resting no disk sleeps, so these are the disks in Box2D (in_box2d of them).
	int* active;
	int active_count;
	int in_box2d;
	int* woken; // the disks a step wakes (in_range's list): attracted by an awake disk or reached by the front
	// Every disk the front has not swept was outside it at the last step (swept_front) and has moved
	// at most unswept_travel since: the ring where the front can find new disks (rb_box2d_find_swept).
	double swept_front;	   // [d]
	double unswept_travel; // [d]
	double* fx;		   // attraction [k]
	double* fy;
	rbCells cells;	   // the disks in Box2D (every disk unless box2d.disable_resting), sorted every step
	// box2d.disable_resting: the disks out of Box2D, which do not move, sorted only when that set
	// grows (the disable pass); one enabled since is no member, as outside tells. On the dish a
	// sort of all 2.32 M disks every step was 18% of the run's samples (docs/performance.md).
	rbCells resting;
	uint8_t* outside; // not in cells: out of Box2D when cells was last sorted
	double cutoff;			// attraction cutoff between centres [d]
	double contact_seconds; // wall time inside b2World_Step [s]
	double own_seconds[RB_BOX2D_PHASE_COUNT]; // and in each of the engine's own passes [s]
	double last_dt;			// the last step's length, 0 before the first [tau]
	double last_substep;	// and its sub-step [tau]
	rbFlowState last_flow;	// and its flow (run.stress: the drag each disk felt)
	b2ContactData* contacts; // run.stress: one body's contacts (contact_capacity of them)
	int contact_capacity;
	// The equation-of-state run (eos.wall_speed > 0): a second wall of kinematic segments, one body
	// each, tangent to the circle R_w at their middles and moving inward with it (the static wall
	// at R_sys stays); segments overlap more as the circle shrinks, which kinematic bodies allow.
	b2BodyId* wall_bodies;
	double* wall_angles; // of each segment's middle [rad]
	int wall_count;
	double wall_radius; // R_w at the state (the end of the last step) [d]
	double wall_speed;	// the segments' inward speed [d / tau]
};

static void rb_box2d_describe( char* buffer, int capacity )
{
	b2Version version = b2GetVersion();
	snprintf( buffer, capacity, "Box2D %d.%d.%d", version.major, version.minor, version.revision );
}

static rbStatus rb_box2d_choose_dt( const rbParams* params, const rbParticles* initial, double* dt, char* note,
									int note_capacity, rbError* error )
{
	(void)initial;
	(void)error;
	*dt = params->dt > 0.0 ? params->dt : RB_BOX2D_DEFAULT_DT;
	snprintf( note, note_capacity, "dt <= %g tau (%s) in sub-steps <= %g tau", *dt, params->dt > 0.0 ? "run.dt" : "box2d default",
			  params->substep );
	return RB_OK;
}

static void rb_box2d_destroy( rbEngine* engine )
{
	if ( engine == NULL )
	{
		return;
	}
	if ( b2World_IsValid( engine->world ) )
	{
		b2DestroyWorld( engine->world );
	}
	free( engine->bodies );
	free( engine->awake );
	free( engine->in_range );
	free( engine->swept );
	free( engine->disabled );
	free( engine->rest_time );
	free( engine->cluster );
	free( engine->active );
	free( engine->woken );
	free( engine->fx );
	free( engine->fy );
	rb_cells_destroy( &engine->cells );
	rb_cells_destroy( &engine->resting );
	free( engine->outside );
	free( engine->contacts );
	free( engine->wall_bodies );
	free( engine->wall_angles );
	rb_particles_destroy( &engine->state );
	free( engine );
}

static void rb_box2d_create_wall( b2WorldId world, const rbParams* params )
{
	double radius = params->radius;
	int segment_count = (int)ceil( 2.0 * M_PI * radius / RB_BOX2D_WALL_SEGMENT );
	segment_count = segment_count < 64 ? 64 : segment_count;
	b2BodyDef body_def = b2DefaultBodyDef();
	body_def.type = b2_staticBody;
	b2BodyId wall = b2CreateBody( world, &body_def );
	b2ShapeDef shape_def = b2DefaultShapeDef();
	shape_def.material.friction = (float)params->friction;
	shape_def.material.restitution = 0.0f;
	for ( int k = 0; k < segment_count; ++k )
	{
		double a0 = 2.0 * M_PI * k / segment_count, a1 = 2.0 * M_PI * ( k + 1 ) / segment_count;
		b2Segment segment = {
			.point1 = { (float)( radius * cos( a0 ) ), (float)( radius * sin( a0 ) ) },
			.point2 = { (float)( radius * cos( a1 ) ), (float)( radius * sin( a1 ) ) },
		};
		b2CreateSegmentShape( wall, &shape_def, &segment );
	}
}

b2WorldId rb_box2d_world_create( const rbParams* params, const rbParticles* initial, const uint8_t* disabled,
								 const b2WorldDef* tasks, b2BodyId* bodies )
{
	b2SetLengthUnitsPerMeter( RB_BOX2D_LENGTH_UNITS );
	b2WorldDef world_def = b2DefaultWorldDef();
	world_def.gravity = ( b2Vec2 ){ 0.0f, 0.0f };
	world_def.enableSleep = params->sleep;
	world_def.maximumLinearSpeed = (float)RB_BOX2D_MAX_SPEED;
	world_def.workerCount = tasks->workerCount;
	world_def.enqueueTask = tasks->enqueueTask;
	world_def.finishTask = tasks->finishTask;
	world_def.userTaskContext = tasks->userTaskContext;
	b2WorldId world = b2CreateWorld( &world_def );

	rb_box2d_create_wall( world, params );

	// One density for all: masses are proportional to areas, as init.c made them.
	b2BodyDef body_def = b2DefaultBodyDef();
	body_def.type = b2_dynamicBody;
	body_def.fixedRotation = params->friction == 0.0; // frictionless disks never spin
	body_def.sleepThreshold = (float)params->sleep_velocity;
	b2ShapeDef shape_def = b2DefaultShapeDef();
	shape_def.material.friction = (float)params->friction;
	shape_def.material.restitution = 0.0f;
	shape_def.enableContactEvents = false;
	for ( int i = 0; i < initial->count; ++i )
	{
		double radius = 0.5 * initial->diameter[i];
		body_def.position = ( b2Vec2 ){ (float)initial->x[i], (float)initial->y[i] };
		body_def.linearVelocity = ( b2Vec2 ){ (float)initial->vx[i], (float)initial->vy[i] };
		body_def.rotation = b2MakeRot( (float)initial->angle[i] );
		body_def.angularVelocity = (float)initial->angular_velocity[i];
		// A resumed run goes on with the disks the front had already passed.
		// Under box2d.disable_resting the engine, not Box2D, takes resting disks out (no sleep).
		body_def.enableSleep = ( initial->flags[i] & RB_PARTICLE_SWEPT ) == 0 && params->disable_resting == false;
		body_def.isEnabled = disabled == NULL || disabled[i] == 0;
		body_def.userData = (void*)(intptr_t)i;
		bodies[i] = b2CreateBody( world, &body_def );
		shape_def.density = (float)( initial->mass[i] / ( M_PI * radius * radius ) );
		b2Circle circle = { .center = { 0.0f, 0.0f }, .radius = (float)radius };
		b2CreateCircleShape( bodies[i], &shape_def, &circle );
	}
	return world;
}

// box2d.disable_resting: sorts into cells the disks whose disabled flag is out (1: out of Box2D,
// 0: in it); the list is a scratch use of cluster.
static void rb_box2d_sort( rbEngine* engine, rbCells* cells, uint8_t out )
{
	int count = engine->state.count, listed = 0;
	for ( int i = 0; i < count; ++i )
	{
		if ( engine->disabled[i] == out )
		{
			engine->cluster[listed++] = i;
		}
	}
	rb_cells_build_list( cells, engine->state.x, engine->state.y, engine->cluster, listed );
}

// The disks in Box2D into cells, every step, from the awake list: under box2d.disable_resting no
// disk sleeps, so the awake disks are those in Box2D, and ascending, as a pass over every disk
// found them, so the cells are the same. Those back in Box2D since the last sort are no longer
// outside (the disable pass marks the ones it takes out).
static void rb_box2d_sort_moving( rbEngine* engine )
{
	assert( engine->active_count == engine->in_box2d );
	for ( int k = 0; k < engine->active_count; ++k )
	{
		int i = engine->active[k];
		assert( ( k == 0 || engine->active[k - 1] < i ) && engine->disabled[i] == 0 ); // each disk in Box2D, once
		engine->outside[i] = 0;
	}
	rb_cells_build_list( &engine->cells, engine->state.x, engine->state.y, engine->active, engine->active_count );
}

// Every disk within the attraction cutoff of disk i, in Box2D or out of it.
static int rb_box2d_neighbours( const rbEngine* engine, int i, int neighbours[RB_NEIGHBOUR_CAPACITY] )
{
	const double* x = engine->state.x;
	const double* y = engine->state.y;
	int found = rb_cells_gather( &engine->cells, x, y, i, engine->cutoff, neighbours, RB_NEIGHBOUR_CAPACITY );
	if ( engine->params.disable_resting )
	{
		int more[RB_NEIGHBOUR_CAPACITY];
		int found_resting = rb_cells_gather( &engine->resting, x, y, i, engine->cutoff, more, RB_NEIGHBOUR_CAPACITY );
		for ( int n = 0; n < found_resting; ++n )
		{
			if ( engine->outside[more[n]] )
			{
				assert( found < RB_NEIGHBOUR_CAPACITY );
				neighbours[found++] = more[n];
			}
		}
	}
	return found;
}

// Marks the disks that start out of Box2D (box2d.disable_resting): a resumed run's resting
// clusters, as they were when it stopped, and every disk of the front's far side at rest with no
// neighbour within attraction range. Nothing acts on such a disk (the fluid ahead of the front
// is at rest, and it touches nothing) until a neighbour comes within range or the front
// arrives, the moments the step brings it back: Box2D would only hold it, awake, until it fell
// asleep. That is about a fifth of a relaxed raft at phi_init 0.3 (the relaxation leaves most
// disks within range of a neighbour): on the dish, 0.45 GB less in Box2D's first, all-awake
// steps (docs/performance.md).
static void rb_box2d_find_idle( rbEngine* engine, const rbParticles* initial )
{
	int count = initial->count;
	const double* x = engine->state.x;
	const double* y = engine->state.y;
	const double* diameter = engine->state.diameter;
	rb_cells_build( &engine->cells, x, y, count );
	for ( int i = 0; i < count; ++i )
	{
		if ( initial->flags[i] & RB_PARTICLE_DISABLED )
		{
			engine->disabled[i] = 1;
			continue;
		}
		bool at_rest = initial->vx[i] == 0.0 && initial->vy[i] == 0.0 && initial->angular_velocity[i] == 0.0;
		bool on_wall = hypot( x[i], y[i] ) + 0.5 * diameter[i] >= engine->params.radius;
		if ( at_rest == false || on_wall || ( initial->flags[i] & RB_PARTICLE_SWEPT ) )
		{
			continue;
		}
		int neighbours[RB_NEIGHBOUR_CAPACITY];
		int found = rb_cells_gather( &engine->cells, x, y, i, engine->cutoff, neighbours, RB_NEIGHBOUR_CAPACITY );
		bool alone = true;
		for ( int n = 0; n < found && alone; ++n )
		{
			int j = neighbours[n];
			double gap = hypot( x[j] - x[i], y[j] - y[i] ) - 0.5 * ( diameter[i] + diameter[j] );
			alone = rb_forces_attraction_at( &engine->forces, gap ) == 0.0;
		}
		engine->disabled[i] = alone;
	}
}

// The moving wall's segments, at R_sys and at rest: kinematic bodies, each a segment of
// RB_BOX2D_WALL_SEGMENT along its local y axis, its local x axis along e_r.
static rbStatus rb_box2d_create_moving_wall( rbEngine* engine )
{
	double radius = engine->params.radius;
	int count = (int)ceil( 2.0 * M_PI * radius / RB_BOX2D_WALL_SEGMENT );
	count = count < 64 ? 64 : count;
	engine->wall_bodies = calloc( (size_t)count, sizeof( b2BodyId ) );
	engine->wall_angles = calloc( (size_t)count, sizeof( double ) );
	if ( engine->wall_bodies == NULL || engine->wall_angles == NULL )
	{
		return RB_ERR_RUNTIME;
	}
	b2ShapeDef shape_def = b2DefaultShapeDef();
	shape_def.material.friction = (float)engine->params.friction;
	shape_def.material.restitution = 0.0f;
	double half = 0.5 * RB_BOX2D_WALL_SEGMENT;
	b2Segment segment = { .point1 = { 0.0f, (float)-half }, .point2 = { 0.0f, (float)half } };
	for ( int k = 0; k < count; ++k )
	{
		double angle = 2.0 * M_PI * ( k + 0.5 ) / count;
		b2BodyDef body_def = b2DefaultBodyDef();
		body_def.type = b2_kinematicBody;
		body_def.position = ( b2Vec2 ){ (float)( radius * cos( angle ) ), (float)( radius * sin( angle ) ) };
		body_def.rotation = b2MakeRot( (float)angle );
		body_def.userData = (void*)(intptr_t)RB_BOX2D_WALL_BODY; // not a disk: no index
		engine->wall_bodies[k] = b2CreateBody( engine->world, &body_def );
		engine->wall_angles[k] = angle;
		b2CreateSegmentShape( engine->wall_bodies[k], &shape_def, &segment );
	}
	engine->wall_count = count;
	return RB_OK;
}

static rbStatus rb_box2d_create( const rbEngineDef* def, rbEngine** out, rbError* error )
{
	const rbParticles* initial = def->initial;
	int count = initial->count;
	rbEngine* engine = calloc( 1, sizeof( rbEngine ) );
	if ( engine == NULL )
	{
		return rb_error_set( error, RB_ERR_RUNTIME, "engine box2d: error: out of memory" );
	}
	engine->params = *def->params;
	engine->forces = rb_forces_make( def->params );
	engine->dt = def->dt;
	assert( def->pool != NULL ); // Box2D's task callbacks need a pool
	engine->tasks = def->pool;

	rbStatus status = rb_particles_create( &engine->state, count, error );
	if ( status != RB_OK )
	{
		rb_box2d_destroy( engine );
		return status;
	}
	double max_diameter = 0.0;
	for ( int i = 0; i < count; ++i )
	{
		engine->state.x[i] = initial->x[i];
		engine->state.y[i] = initial->y[i];
		engine->state.diameter[i] = initial->diameter[i];
		engine->state.mass[i] = initial->mass[i];
		engine->state.angle[i] = initial->angle[i];
		max_diameter = fmax( max_diameter, initial->diameter[i] );
	}
	engine->bodies = calloc( (size_t)count, sizeof( b2BodyId ) );
	engine->awake = malloc( (size_t)count );
	engine->in_range = calloc( (size_t)count, 1 );
	engine->swept = calloc( (size_t)count, 1 );
	engine->disabled = calloc( (size_t)count, 1 );
	engine->rest_time = calloc( (size_t)count, sizeof( float ) );
	engine->cluster = malloc( (size_t)count * sizeof( int ) );
	engine->active = malloc( (size_t)count * sizeof( int ) );
	engine->woken = malloc( (size_t)count * sizeof( int ) );
	engine->fx = calloc( (size_t)count, sizeof( double ) );
	engine->fy = calloc( (size_t)count, sizeof( double ) );
	if ( engine->bodies == NULL || engine->awake == NULL || engine->in_range == NULL || engine->swept == NULL ||
		 engine->disabled == NULL || engine->rest_time == NULL || engine->cluster == NULL || engine->active == NULL ||
		 engine->woken == NULL || engine->fx == NULL || engine->fy == NULL )
	{
		rb_box2d_destroy( engine );
		return rb_error_set( error, RB_ERR_RUNTIME, "engine box2d: error: out of memory for %d bodies", count );
	}
	engine->cutoff = rb_forces_cutoff( &engine->forces, max_diameter );
	status = rb_cells_create( &engine->cells, engine->params.radius, engine->cutoff, count, error );
	if ( status == RB_OK && engine->params.disable_resting )
	{
		status = rb_cells_create( &engine->resting, engine->params.radius, engine->cutoff, count, error );
		engine->outside = calloc( (size_t)count, 1 );
		if ( status == RB_OK && engine->outside == NULL )
		{
			status = rb_error_set( error, RB_ERR_RUNTIME, "engine box2d: error: out of memory for %d bodies", count );
		}
	}
	if ( status != RB_OK )
	{
		rb_box2d_destroy( engine );
		return status;
	}

	b2WorldDef tasks = { .workerCount = RB_TASKS_WORKERS,
						 .enqueueTask = rb_tasks_enqueue,
						 .finishTask = rb_tasks_finish,
						 .userTaskContext = engine->tasks };
	if ( engine->params.disable_resting )
	{
		rb_box2d_find_idle( engine, initial );
	}
	engine->world = rb_box2d_world_create( &engine->params, initial, engine->disabled, &tasks, engine->bodies );
	for ( int i = 0; i < count; ++i )
	{
		engine->swept[i] = initial->flags[i] & RB_PARTICLE_SWEPT;
		// Box2D's positions, in float, from the first step on.
		engine->state.x[i] = (float)initial->x[i];
		engine->state.y[i] = (float)initial->y[i];
		engine->awake[i] = engine->disabled[i] == 0;
		if ( engine->awake[i] )
		{
			engine->active[engine->active_count++] = i;
		}
	}
	engine->in_box2d = engine->active_count;
	if ( engine->params.disable_resting )
	{
		rb_box2d_sort( engine, &engine->resting, 1 ); // at Box2D's positions
		memcpy( engine->outside, engine->disabled, (size_t)(unsigned)count );
	}
	engine->wall_radius = engine->params.radius;
	if ( engine->params.wall_speed > 0.0 && rb_box2d_create_moving_wall( engine ) != RB_OK )
	{
		rb_box2d_destroy( engine );
		return rb_error_set( error, RB_ERR_RUNTIME, "engine box2d: error: out of memory for the moving wall" );
	}
	*out = engine;
	return RB_OK;
}

// Places the moving wall's segments on the circle of the given radius, moving inward at speed.
static void rb_box2d_place_moving_wall( rbEngine* engine, double radius, double speed )
{
	for ( int k = 0; k < engine->wall_count; ++k )
	{
		double c = cos( engine->wall_angles[k] ), s = sin( engine->wall_angles[k] );
		b2Body_SetTransform( engine->wall_bodies[k], ( b2Vec2 ){ (float)( radius * c ), (float)( radius * s ) },
							 b2MakeRot( (float)engine->wall_angles[k] ) );
		b2Body_SetLinearVelocity( engine->wall_bodies[k], ( b2Vec2 ){ (float)( -speed * c ), (float)( -speed * s ) } );
	}
}

typedef struct rbBox2dForceTask
{
	rbEngine* engine;
	rbFlowState flow;
	double h; // Box2D's sub-step [tau]
} rbBox2dForceTask;

void rb_box2d_drive( const rbFlowState* flow, double h, double x, double y, double mass, double fx, double fy,
					 b2Vec2* force, float* damping )
{
	double drag = rb_flow_drag_at( flow, x, y );
	double gamma = drag / mass;
	double scale = 1.0 / ( 1.0 + h * gamma );
	double ux, uy;
	rb_flow_velocity( flow, x, y, &ux, &uy );
	*force = ( b2Vec2 ){ (float)( scale * ( fx + drag * ux ) ), (float)( scale * ( fy + drag * uy ) ) };
	*damping = (float)gamma;
}

// Box2D's body setters touch only that body's simulation record, so distinct bodies may be set
// from several threads while the world is not stepping.
static void rb_box2d_apply_forces( int start, int end, uint32_t block, void* context )
{
	(void)block;
	const rbBox2dForceTask* task = context;
	rbEngine* engine = task->engine;
	for ( int k = start; k < end; ++k )
	{
		int i = engine->active[k];
		b2Vec2 force;
		float damping;
		rb_box2d_drive( &task->flow, task->h, engine->state.x[i], engine->state.y[i], engine->state.mass[i],
						engine->fx[i], engine->fy[i], &force, &damping );
		b2Body_SetLinearDamping( engine->bodies[i], damping );
		b2Body_ApplyForceToCenter( engine->bodies[i], force, false );
	}
}

// Sub-steps of at most run.substep: the soft contacts' overlap under a load grows as h^2.
int rb_box2d_substep_count( const rbParams* params, double dt )
{
	int substeps = (int)ceil( dt / params->substep - 1e-9 );
	return substeps < 1 ? 1 : substeps;
}

// A disk at rest for the disable pass: out of Box2D already, or ahead of the front and slower
// than box2d.sleep_velocity for the last RB_BOX2D_TIME_TO_REST.
static bool rb_box2d_resting( const rbEngine* engine, int i )
{
	return engine->disabled[i] || ( engine->swept[i] == 0 && engine->rest_time[i] >= RB_BOX2D_TIME_TO_REST );
}

// Disables every resting cluster: disks linked by gaps within the cutoff, all resting, and out
// of reach of every other disk. Only a cluster with a disk still in Box2D can be taken out, so the
// search starts from those (the awake list) and follows each one's links, through the disks out
// of Box2D it touches: the clusters near the moving disks instead of a pass over every disk (on
// the dish, 2.32 M, most of them out). Cells are exact here (sorted this step, the disks out of
// Box2D unmoved since theirs), so a link found from either end is found from both: each search
// finds the whole cluster. Returns how many disks it took out, in ascending order, as the pass
// over every disk did (Box2D's state after a disable depends on the order).
static int rb_box2d_disable_resting( rbEngine* engine )
{
	// in_range is free (zero) between steps: here 1 marks a disk of a cluster already searched, 2
	// one to take out; cluster holds the clusters searched, one after the other.
	uint8_t* seen = engine->in_range;
	int* members = engine->cluster;
	int member_count = 0;
	for ( int k = 0; k < engine->active_count; ++k )
	{
		int start = engine->active[k];
		if ( seen[start] || rb_box2d_resting( engine, start ) == false )
		{
			continue;
		}
		int first = member_count;
		bool moving = false;
		seen[start] = 1;
		members[member_count++] = start;
		for ( int m = first; m < member_count; ++m )
		{
			int neighbours[RB_NEIGHBOUR_CAPACITY];
			int found = rb_box2d_neighbours( engine, members[m], neighbours );
			for ( int n = 0; n < found; ++n )
			{
				int j = neighbours[n];
				if ( rb_box2d_resting( engine, j ) == false )
				{
					moving = true;
				}
				else if ( seen[j] == 0 )
				{
					seen[j] = 1;
					members[member_count++] = j;
				}
			}
		}
		for ( int m = first; m < member_count && moving == false; ++m )
		{
			seen[members[m]] = 2;
		}
	}
	int disabled = 0;
	for ( int k = 0; k < engine->active_count; ++k )
	{
		int i = engine->active[k];
		if ( seen[i] == 2 )
		{
			b2Body_Disable( engine->bodies[i] );
			engine->disabled[i] = 1;
			engine->outside[i] = 1; // out of the cells from the sort that follows
			engine->awake[i] = 0;
			engine->in_box2d -= 1;
			disabled += 1;
		}
	}
	for ( int m = 0; m < member_count; ++m )
	{
		seen[members[m]] = 0;
	}
	return disabled;
}

// Brings disk i's whole cluster back into Box2D, awake, and appends its disks to the awake list.
static void rb_box2d_enable_cluster( rbEngine* engine, int i )
{
	int* stack = engine->cluster;
	int depth = 0;
	engine->disabled[i] = 0;
	stack[depth++] = i;
	while ( depth > 0 )
	{
		int k = stack[--depth];
		b2Body_Enable( engine->bodies[k] ); // into Box2D's awake set
		engine->awake[k] = 1; // taken: the wake rule below must not add it twice
		engine->rest_time[k] = 0.0f;
		engine->active[engine->active_count++] = k;
		engine->in_box2d += 1;
		// Every disk out of Box2D is in the resting cells.
		int neighbours[RB_NEIGHBOUR_CAPACITY];
		int found = rb_cells_gather( &engine->resting, engine->state.x, engine->state.y, k, engine->cutoff, neighbours,
									 RB_NEIGHBOUR_CAPACITY );
		for ( int n = 0; n < found; ++n )
		{
			int j = neighbours[n];
			if ( engine->disabled[j] )
			{
				engine->disabled[j] = 0;
				stack[depth++] = j;
			}
		}
	}
}

// Adds the time since *mark to a phase of the step and moves the mark on.
static void rb_box2d_clock_phase( rbEngine* engine, rbBox2dPhase phase, double* mark )
{
	double now = rb_engine_clock();
	engine->own_seconds[phase] += now - *mark;
	*mark = now;
}

// The awake list without the disks the disable pass has just taken out, still ascending.
static void rb_box2d_drop_disabled( rbEngine* engine )
{
	int kept = 0;
	for ( int k = 0; k < engine->active_count; ++k )
	{
		int i = engine->active[k];
		if ( engine->awake[i] )
		{
			engine->active[kept++] = i;
		}
	}
	engine->active_count = kept;
}

// Records in in_range, after the disks already there, those of cells first to last of a row
// (with member[i] set; member NULL: all) that the front reaches this step: not yet swept, and
// x^2 + y^2 < front^2, the test a pass over every disk made.
static void rb_box2d_scan_span( rbEngine* engine, const rbCells* cells, const uint8_t* member, int row, int first,
								int last, double front, rbInRange* in_range )
{
	if ( first > last )
	{
		return;
	}
	const double* x = engine->state.x;
	const double* y = engine->state.y;
	int start, end;
	rb_cells_row_span( cells, row, first, last, &start, &end );
	for ( int slot = start; slot < end; ++slot )
	{
		int i = cells->cell_particle[slot];
		if ( ( member != NULL && member[i] == 0 ) || engine->swept[i] || engine->in_range[i] )
		{
			continue;
		}
		if ( x[i] * x[i] + y[i] * y[i] < front * front )
		{
			engine->in_range[i] = 1;
			in_range->list[in_range->count++] = i;
		}
	}
}

// The same for the cells that meet the ring inner <= r < outer, row by row: in each, the cells
// the outer circle reaches less those wholly inside the inner one.
static void rb_box2d_scan_ring( rbEngine* engine, const rbCells* cells, const uint8_t* member, double inner, double outer,
								double front, rbInRange* in_range )
{
	double size = cells->cell_size, origin = cells->origin;
	int side = cells->side;
	int row_low = rb_cells_coordinate( cells, -outer ), row_high = rb_cells_coordinate( cells, outer );
	for ( int row = row_low; row <= row_high; ++row )
	{
		// The row's extent in y, open outward at the grid's edge, whose cells also hold the
		// positions beyond it (rb_cells_coordinate).
		double y0 = row == 0 ? -INFINITY : origin + row * size;
		double y1 = row == side - 1 ? INFINITY : origin + ( row + 1 ) * size;
		double near = y0 > 0.0 ? y0 : ( y1 < 0.0 ? -y1 : 0.0 ), far = fmax( fabs( y0 ), fabs( y1 ) );
		if ( near >= outer )
		{
			continue;
		}
		double reach = sqrt( outer * outer - near * near );
		int first = rb_cells_coordinate( cells, -reach ), last = rb_cells_coordinate( cells, reach );
		if ( inner <= 0.0 || far >= inner )
		{
			rb_box2d_scan_span( engine, cells, member, row, first, last, front, in_range );
			continue;
		}
		// The columns strictly between those holding -hole and hole lie within |x| <= hole, so
		// every point of theirs within r <= inner (hole < reach: they lie within first to last).
		double hole = sqrt( inner * inner - far * far );
		int hole_first = rb_cells_coordinate( cells, -hole ) + 1, hole_last = rb_cells_coordinate( cells, hole ) - 1;
		rb_box2d_scan_span( engine, cells, member, row, first, hole_first - 1, front, in_range );
		rb_box2d_scan_span( engine, cells, member, row, hole_last + 1 > hole_first ? hole_last + 1 : hole_first, last, front,
							in_range );
	}
}

// The bounds' rounding is far below this [d]; the test on each disk is exact.
#define RB_BOX2D_RING_MARGIN 1e-6

// Records in in_range the disks the front reaches this step. Every disk it has not swept was
// outside its circle at the last step and has moved at most unswept_travel since, so they lie in
// the ring from there to the front's circle now: its band of the cells instead of a pass over
// every disk (2.32 M on the dish).
static void rb_box2d_find_swept( rbEngine* engine, double front, rbInRange* in_range )
{
	if ( front > 0.0 )
	{
		double inner = engine->swept_front - engine->unswept_travel - RB_BOX2D_RING_MARGIN;
		double outer = front + RB_BOX2D_RING_MARGIN;
		rb_box2d_scan_ring( engine, &engine->cells, NULL, inner, outer, front, in_range );
		if ( engine->params.disable_resting )
		{
			// The disks out of Box2D are the resting cells' members still outside.
			rb_box2d_scan_ring( engine, &engine->resting, engine->outside, inner, outer, front, in_range );
		}
	}
	engine->swept_front = front;
}

static int rb_box2d_compare_index( const void* a, const void* b )
{
	int i = *(const int*)a, j = *(const int*)b;
	return ( i > j ) - ( i < j );
}

// The wake rule, on the disks in in_range, in ascending order as a pass over every disk took
// them (Box2D's state after a wake depends on the order): a disk the front reaches never sleeps
// again, and one reached or attracted by an awake disk is woken, or brought back into Box2D with
// its cluster. Appends them to the awake list and clears their flags.
static void rb_box2d_wake( rbEngine* engine, double front, rbInRange* in_range )
{
	const double* x = engine->state.x;
	const double* y = engine->state.y;
	qsort( in_range->list, (size_t)in_range->count, sizeof( int ), rb_box2d_compare_index );
	for ( int k = 0; k < in_range->count; ++k )
	{
		int i = in_range->list[k];
		bool newly_swept = engine->swept[i] == 0 && x[i] * x[i] + y[i] * y[i] < front * front;
		if ( newly_swept )
		{
			engine->swept[i] = 1;
			b2Body_EnableSleep( engine->bodies[i], false );
		}
		if ( engine->disabled[i] )
		{
			rb_box2d_enable_cluster( engine, i );
		}
		else if ( engine->awake[i] == 0 )
		{
			b2Body_SetAwake( engine->bodies[i], true );
			engine->awake[i] = 1;
			engine->active[engine->active_count++] = i;
		}
	}
	for ( int k = 0; k < in_range->count; ++k )
	{
		engine->in_range[in_range->list[k]] = 0;
	}
}

// The awake list from Box2D's move events after a step, ascending again: the listed disks still
// awake in their order, the ones woken in the step (by the wake rule, or by Box2D itself through a
// contact with an awake island) sorted and merged in. awake[i] is 1 for a listed disk before,
// and, while the events are read, 3 for one listed and still awake, 2 for one awake and not listed.
static void rb_box2d_list_awake( rbEngine* engine, int woken_start, int fresh_count )
{
	int* fresh = engine->cluster;
	int kept = 0;
	for ( int k = 0; k < engine->active_count; ++k )
	{
		int i = engine->active[k];
		bool still = engine->awake[i] == 3;
		engine->awake[i] = still;
		if ( still && k < woken_start )
		{
			engine->active[kept++] = i;
		}
		else if ( still )
		{
			fresh[fresh_count++] = i;
		}
	}
	qsort( fresh, (size_t)fresh_count, sizeof( int ), rb_box2d_compare_index );
	// Merged from the end: the kept disks move up only into slots already read.
	int a = kept - 1, b = fresh_count - 1;
	for ( int slot = kept + fresh_count - 1; b >= 0; --slot )
	{
		if ( a >= 0 && engine->active[a] > fresh[b] )
		{
			engine->active[slot] = engine->active[a--];
		}
		else
		{
			engine->awake[fresh[b]] = 1;
			engine->active[slot] = fresh[b--];
		}
	}
	engine->active_count = kept + fresh_count;
}

// Reads Box2D's move events after a step: the positions, the rest times (box2d.disable_resting),
// the farthest an unswept disk moved, and the awake list.
static rbStatus rb_box2d_read_moves( rbEngine* engine, double t, double dt, int woken_start, rbError* error )
{
	int count = engine->state.count;
	int* fresh = engine->cluster; // free once the step's clusters are back in Box2D
	int fresh_count = 0;
	double travel = 0.0;
	b2BodyEvents events = b2World_GetBodyEvents( engine->world );
	for ( int e = 0; e < events.moveCount; ++e )
	{
		const b2BodyMoveEvent* event = events.moveEvents + e;
		int i = (int)(intptr_t)event->userData;
		if ( i == RB_BOX2D_WALL_BODY )
		{
			continue; // a segment of the moving wall
		}
		assert( 0 <= i && i < count );
		double dx = event->transform.p.x - engine->state.x[i], dy = event->transform.p.y - engine->state.y[i];
		if ( engine->params.disable_resting )
		{
			bool slow = dx * dx + dy * dy < engine->params.sleep_velocity * engine->params.sleep_velocity * dt * dt;
			float rested = slow ? engine->rest_time[i] + (float)dt : 0.0f;
			engine->came_to_rest += engine->rest_time[i] < RB_BOX2D_TIME_TO_REST && rested >= RB_BOX2D_TIME_TO_REST;
			engine->rest_time[i] = rested;
		}
		if ( engine->swept[i] == 0 )
		{
			travel = fmax( travel, dx * dx + dy * dy );
		}
		engine->state.x[i] = event->transform.p.x;
		engine->state.y[i] = event->transform.p.y;
		if ( event->fellAsleep == false )
		{
			assert( engine->awake[i] <= 1 ); // one event per body
			if ( engine->awake[i] == 0 )
			{
				fresh[fresh_count++] = i;
			}
			engine->awake[i] = engine->awake[i] == 1 ? 3 : 2;
		}
		if ( isfinite( event->transform.p.x ) == false || isfinite( event->transform.p.y ) == false )
		{
			return rb_error_set( error, RB_ERR_RUNTIME, "engine box2d: error: particle %d: position not finite at t = %g",
								 i, t + dt );
		}
	}
	engine->unswept_travel = sqrt( travel );
	rb_box2d_list_awake( engine, woken_start, fresh_count );
	return RB_OK;
}

static rbStatus rb_box2d_step( rbEngine* engine, const rbFlowState* flow, double t, double dt, rbError* error )
{
	assert( 0.0 < dt && dt <= engine->dt * ( 1.0 + 1e-12 ) );
	int count = engine->state.count;
	int substeps = rb_box2d_substep_count( &engine->params, dt );
	double h = dt / substeps;
	double front = flow->front_radius;
	const double* x = engine->state.x;
	const double* y = engine->state.y;

	double mark = rb_engine_clock();
	bool disable_resting = engine->params.disable_resting;
	const rbCells* resting = disable_resting ? &engine->resting : NULL;
	if ( disable_resting == false )
	{
		rb_cells_build( &engine->cells, x, y, count );
	}
	else
	{
		rb_box2d_sort_moving( engine );
		if ( engine->step_count % RB_BOX2D_DISABLE_INTERVAL == 0 ||
			 engine->came_to_rest > RB_BOX2D_DISABLE_RESTED_FRACTION * count )
		{
			rb_box2d_clock_phase( engine, RB_BOX2D_PHASE_CELLS, &mark );
			engine->came_to_rest = 0;
			if ( rb_box2d_disable_resting( engine ) > 0 )
			{
				// The resting cells gain the disks just taken out (and drop those back in Box2D).
				rb_box2d_drop_disabled( engine );
				rb_box2d_sort( engine, &engine->resting, 1 );
				rb_box2d_sort_moving( engine );
			}
			rb_box2d_clock_phase( engine, RB_BOX2D_PHASE_REST, &mark );
		}
	}
	engine->step_count += 1;
	rb_box2d_clock_phase( engine, RB_BOX2D_PHASE_CELLS, &mark );

	// The awake disks' attraction; the disks it finds in range that are not awake, and those the
	// front reaches, are woken, and their attraction follows.
	int woken_start = engine->active_count;
	rbInRange in_range = { .skip = engine->awake, .flag = engine->in_range, .list = engine->woken };
	rb_forces_attraction( &engine->forces, &engine->cells, resting, engine->outside, &engine->state, engine->active,
						  engine->active_count, engine->fx, engine->fy, &in_range, engine->tasks );
	rb_box2d_clock_phase( engine, RB_BOX2D_PHASE_ATTRACTION, &mark );
	rb_box2d_find_swept( engine, front, &in_range );
	rb_box2d_wake( engine, front, &in_range );
	rb_box2d_clock_phase( engine, RB_BOX2D_PHASE_WAKE, &mark );
	rb_forces_attraction( &engine->forces, &engine->cells, resting, engine->outside, &engine->state,
						  engine->active + woken_start, engine->active_count - woken_start, engine->fx, engine->fy,
						  NULL, engine->tasks );
	rb_box2d_clock_phase( engine, RB_BOX2D_PHASE_ATTRACTION, &mark );

	rbBox2dForceTask task = { .engine = engine, .flow = *flow, .h = h };
	rb_tasks_parallel_for( engine->tasks, engine->active_count, RB_BOX2D_MIN_RANGE, rb_box2d_apply_forces, &task );

	double wall_speed = 0.0;
	if ( engine->wall_count > 0 )
	{
		// The flow's R_w is at the middle of the step: the wall starts the step half a step out.
		// A flow without a moving wall (the relaxation) leaves it at R_sys, at rest.
		wall_speed = flow->wall_radius > 0.0 ? flow->wall_speed : 0.0;
		double start = flow->wall_radius > 0.0 ? flow->wall_radius + 0.5 * dt * wall_speed : engine->params.radius;
		// Box2D moves the kinematic segments itself; they are placed only where they are not
		// already (the first step, after the relaxation or a resume) or when the speed changes.
		if ( fabs( start - engine->wall_radius ) > RB_BOX2D_WALL_SLIP || wall_speed != engine->wall_speed )
		{
			rb_box2d_place_moving_wall( engine, start, wall_speed );
			engine->wall_speed = wall_speed;
		}
		engine->wall_radius = start - dt * wall_speed;
	}
	rb_box2d_clock_phase( engine, RB_BOX2D_PHASE_DRIVE, &mark );
	b2World_Step( engine->world, (float)dt, substeps );
	double stepped = rb_engine_clock();
	engine->contact_seconds += stepped - mark;
	mark = stepped;
	engine->last_dt = dt;
	engine->last_substep = h;
	engine->last_flow = *flow;
	rbStatus status = rb_box2d_read_moves( engine, t, dt, woken_start, error );
	rb_box2d_clock_phase( engine, RB_BOX2D_PHASE_MOVES, &mark );
	return status;
}

static void rb_box2d_read_state( rbEngine* engine, rbParticles* state )
{
	assert( state->count == engine->state.count );
	// Frictionless disks are created with fixed rotation (rb_box2d_world_create): their angle
	// stays as created and they never spin, so two of the three body lookups are saved.
	bool fixed_rotation = engine->params.friction == 0.0;
	for ( int i = 0; i < state->count; ++i )
	{
		b2Vec2 v = b2Body_GetLinearVelocity( engine->bodies[i] );
		state->x[i] = engine->state.x[i];
		state->y[i] = engine->state.y[i];
		state->vx[i] = v.x;
		state->vy[i] = v.y;
		if ( fixed_rotation )
		{
			state->angle[i] = engine->state.angle[i];
			state->angular_velocity[i] = 0.0;
		}
		else
		{
			state->angle[i] = b2Rot_GetAngle( b2Body_GetRotation( engine->bodies[i] ) );
			state->angular_velocity[i] = b2Body_GetAngularVelocity( engine->bodies[i] );
		}
		state->flags[i] = ( engine->swept[i] ? RB_PARTICLE_SWEPT : 0 ) | ( engine->disabled[i] ? RB_PARTICLE_DISABLED : 0 );
	}
}

static double rb_box2d_contact_seconds( const rbEngine* engine )
{
	return engine->contact_seconds;
}

static void rb_box2d_describe_own_seconds( const rbEngine* engine, char* buffer, int capacity )
{
	int length = 0;
	for ( int p = 0; p < RB_BOX2D_PHASE_COUNT && length < capacity; ++p )
	{
		length += snprintf( buffer + length, (size_t)( capacity - length ), "%s%s %.3g s", p > 0 ? ", " : "",
							rb_box2d_phase_names[p], engine->own_seconds[p] );
	}
}

// The contact virial from Box2D's contact data (stress.h). Per manifold point Box2D 3.1 keeps
// normalImpulse, the accumulated impulse of the last sub-step after its relax iteration: the
// impulse that sub-step applied (its warm start plus the solve's and the relax's increments,
// contact_solver.c), so normalImpulse / h is the normal force of the step's last sub-step, h the
// sub-step. (Its totalNormalImpulse is no such measure in 3.1: it adds the accumulated impulse
// after both the solve and the relax of every sub-step, about twice the applied impulse, the
// biased solve's push included; tests/c/test_stress.c measured 1.95 times the load.) Friction is
// read the same way, tangentImpulse / h. Restitution is 0, so no impulse follows the sub-steps.
// The impulse J is not yet the model's contact force: rb_box2d_drive scales the body force by
// 1 / (1 + h c/m) and Box2D divides the velocity by the same factor before the contacts act, so
// a disk's velocity after a sub-step is v' = (v + h (F + c u)/m) / (1 + h c/m) + J/m, which is
// the backward-Euler step of model.md, v' = (v + h (F + c u + F_c)/m) / (1 + h c/m), with the
// contact force F_c = (J / h) (1 + h c/m). So disk i's share of each of its contacts is scaled by
// its own 1 + h c_i/m_i (c_i its drag in the last step): a pair of unequal masses then breaks
// Newton's third law by h c |1/m_i - 1/m_j|, under 2% (h c at most 0.02 in a run), as the
// scheme itself does. Without it a pair at rest under a load L carried L / (1 + h c/m).
// The manifold normal n points from shape A to shape B: B receives +(F_n n + F_t t), t =
// b2RightPerp(n), A the opposite. A pair adds (1/2) r_ij (x) f_ij to each disk; the wall (the one
// static body) adds -b (x) f, b = (R_sys - r_i) e_r. Contacts of a sleeping island keep the
// impulses of the step it fell asleep; disks out of Box2D (box2d.disable_resting, which
// run.stress refuses) have none.
static rbStatus rb_box2d_contact_virial( rbEngine* engine, rbVirial* virial, double* wall_force, rbError* error )
{
	int count = engine->state.count;
	assert( virial->count == count );
	rb_virial_clear( virial );
	*wall_force = 0.0;
	if ( engine->last_dt <= 0.0 )
	{
		return RB_OK; // no step solved yet: no impulse to read
	}
	const double* x = engine->state.x;
	const double* y = engine->state.y;
		double wall = 0.0;
	for ( int i = 0; i < count; ++i )
	{
		if ( engine->disabled[i] )
		{
			continue;
		}
		int capacity = b2Body_GetContactCapacity( engine->bodies[i] );
		if ( capacity > engine->contact_capacity )
		{
			b2ContactData* grown = realloc( engine->contacts, (size_t)capacity * sizeof( b2ContactData ) );
			if ( grown == NULL )
			{
				return rb_error_set( error, RB_ERR_RUNTIME, "engine box2d: error: run.stress: out of memory for the "
									 "%d contacts of disk %d", capacity, i );
			}
			engine->contacts = grown;
			engine->contact_capacity = capacity;
		}
		int found = b2Body_GetContactData( engine->bodies[i], engine->contacts, capacity );
		double scale = 1.0 + engine->last_substep * rb_flow_drag_at( &engine->last_flow, x[i], y[i] ) /
								 engine->state.mass[i];
		for ( int c = 0; c < found; ++c )
		{
			const b2ContactData* data = engine->contacts + c;
			const b2Manifold* manifold = &data->manifold;
			b2BodyId body_a = b2Shape_GetBody( data->shapeIdA );
			b2BodyId body_b = b2Shape_GetBody( data->shapeIdB );
			bool is_a = B2_ID_EQUALS( body_a, engine->bodies[i] );
			assert( is_a || B2_ID_EQUALS( body_b, engine->bodies[i] ) );
			b2BodyId other = is_a ? body_b : body_a;
			double normal_impulse = 0.0, tangent_impulse = 0.0;
			for ( int p = 0; p < manifold->pointCount; ++p )
			{
				normal_impulse += manifold->points[p].normalImpulse;
				tangent_impulse += manifold->points[p].tangentImpulse;
			}
			double normal_force = scale * normal_impulse / engine->last_substep;
			double tangent_force = scale * tangent_impulse / engine->last_substep;
			double nx = manifold->normal.x, ny = manifold->normal.y;
			double tx = ny, ty = -nx; // b2RightPerp
			double sign = is_a ? -1.0 : 1.0;
			double fx = sign * ( normal_force * nx + tangent_force * tx );
			double fy = sign * ( normal_force * ny + tangent_force * ty );
			b2BodyType other_type = b2Body_GetType( other );
			if ( other_type != b2_dynamicBody )
			{
				// The static wall at R_sys, or the moving one at R_w (kinematic).
				double radius = other_type == b2_kinematicBody ? engine->wall_radius : engine->params.radius;
				double ri = sqrt( x[i] * x[i] + y[i] * y[i] );
				if ( ri > 0.0 )
				{
					double ex = x[i] / ri, ey = y[i] / ri;
					rb_virial_add( virial, i, -( radius - ri ), ex, ey, fx, fy );
				}
				wall += normal_force;
				continue;
			}
			int j = (int)(intptr_t)b2Body_GetUserData( other );
			assert( 0 <= j && j < count && j != i );
			rb_virial_add( virial, i, 0.5, x[i] - x[j], y[i] - y[j], fx, fy );
		}
	}
	*wall_force = wall;
	return RB_OK;
}

const rbEngineClass rb_engine_box2d = {
	.name = "box2d",
	.describe = rb_box2d_describe,
	.choose_dt = rb_box2d_choose_dt,
	.create = rb_box2d_create,
	.step = rb_box2d_step,
	.read_state = rb_box2d_read_state,
	.destroy = rb_box2d_destroy,
	.contact_seconds = rb_box2d_contact_seconds,
	.describe_own_seconds = rb_box2d_describe_own_seconds,
	.contact_virial = rb_box2d_contact_virial,
};
