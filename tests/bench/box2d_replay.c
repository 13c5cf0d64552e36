// Box2D's own thread scaling on a raftbox state: builds the box2d engine's world from a
// trajectory's checkpoint (rb_box2d_world_create) and steps it through b2World_Step alone.
// Each step first gives every awake disk the force and damping the engine would give it at
// the checkpoint (the attraction and drag there, held fixed; not timed).
//
//   box2d_replay COPY.h5 STEPS box2d           Box2D's own single-thread path (no task callbacks)
//   box2d_replay COPY.h5 STEPS tasks           the same, each task Box2D hands out run at once and
//                                             timed: the work Box2D can spread over workers
//   box2d_replay COPY.h5 STEPS THREADS WORKERS raftbox's task pool, Box2D's workerCount WORKERS
//
// COPY.h5 is opened for writing as --resume does, so pass a copy. Prints one JSON line: the
// wall time inside b2World_Step [s] and the sums of Box2D's step profile [ms].
#include "cells.h"
#include "checkpoint.h"
#include "engine.h"
#include "engine_box2d.h"
#include "flow.h"
#include "forces.h"
#include "output.h"
#include "tasks.h"

#include <box2d/box2d.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RB_REPLAY_FIELD_COUNT ( sizeof( b2Profile ) / sizeof( float ) )

static const char* rb_replay_fields[] = { "step", "pairs", "collide", "solve", "mergeIslands", "prepareStages",
										  "solveConstraints", "prepareConstraints", "integrateVelocities", "warmStart",
										  "solveImpulses", "integratePositions", "relaxImpulses", "applyRestitution",
										  "storeImpulses", "splitIslands", "transforms", "hitEvents", "refit",
										  "bullets", "sleepIslands", "sensors" };
_Static_assert( sizeof( rb_replay_fields ) / sizeof( rb_replay_fields[0] ) == RB_REPLAY_FIELD_COUNT,
				"one name per b2Profile field" );

// The tasks mode: Box2D's default (each task run at once on the caller), timed.
static double rb_replay_task_seconds = 0.0;
static long long rb_replay_task_count = 0;

static void* rb_replay_enqueue( b2TaskCallback* task, int item_count, int min_range, void* task_context,
								void* user_context )
{
	(void)min_range;
	(void)user_context;
	double started = rb_engine_clock();
	task( 0, item_count, 0, task_context );
	rb_replay_task_seconds += rb_engine_clock() - started;
	rb_replay_task_count += 1;
	return NULL;
}

static void rb_replay_finish( void* user_task, void* user_context )
{
	(void)user_task;
	(void)user_context;
}

// VmHWM of /proc/self/status [KB], or -1 where there is none.
static long rb_replay_peak_rss_kb( void )
{
	FILE* status = fopen( "/proc/self/status", "r" );
	long peak = -1;
	char line[256];
	while ( status != NULL && fgets( line, sizeof( line ), status ) != NULL )
	{
		if ( sscanf( line, "VmHWM: %ld", &peak ) == 1 )
		{
			break;
		}
	}
	if ( status != NULL )
	{
		fclose( status );
	}
	return peak;
}

static int rb_replay_fail( const rbError* error )
{
	fprintf( stderr, "%s\n", error->message );
	return 1;
}

int main( int argc, char** argv )
{
	if ( argc != 4 && argc != 5 )
	{
		fprintf( stderr, "usage: box2d_replay COPY.h5 STEPS box2d|tasks|THREADS WORKERS\n" );
		return 2;
	}
	const char* path = argv[1];
	int steps = atoi( argv[2] );
	bool timed = strcmp( argv[3], "tasks" ) == 0;
	bool own = timed || strcmp( argv[3], "box2d" ) == 0;
	int threads = own ? 1 : atoi( argv[3] );
	int workers = own ? 1 : atoi( argv[4] );
	if ( steps < 1 || threads < 1 || threads > RB_TASKS_WORKERS || workers < 1 || workers > RB_TASKS_WORKERS ||
		 ( own && argc != 4 ) )
	{
		fprintf( stderr, "box2d_replay: error: bad STEPS, THREADS or WORKERS\n" );
		return 2;
	}

	rbError error = { 0 };
	rbParams params = rb_params_default();
	rbParticles state;
	rbCheckpoint checkpoint;
	rbOutput* output = NULL;
	rbStatus status = rb_checkpoint_read_params( path, &params, &error );
	status = status == RB_OK ? rb_params_validate( &params, &error ) : status;
	status = status == RB_OK ? rb_output_resume( &output, path, "box2d_replay", "checkout", &state, &checkpoint, &error ) : status;
	if ( status != RB_OK )
	{
		return rb_replay_fail( &error );
	}
	rb_output_close( output, false, "replayed by box2d_replay", &error );
	int count = state.count;

	// The forces of the checkpoint: the attraction between every pair, the drag of the flow at
	// the middle of the next step.
	rbForceDef forces = rb_forces_make( &params );
	double max_diameter = 0.0;
	for ( int i = 0; i < count; ++i )
	{
		max_diameter = fmax( max_diameter, state.diameter[i] );
	}
	rbCells cells;
	int* all = malloc( (size_t)count * sizeof( int ) );
	double* fx = calloc( (size_t)count, sizeof( double ) );
	double* fy = calloc( (size_t)count, sizeof( double ) );
	b2Vec2* force = malloc( (size_t)count * sizeof( b2Vec2 ) );
	float* damping = malloc( (size_t)count * sizeof( float ) );
	b2BodyId* bodies = malloc( (size_t)count * sizeof( b2BodyId ) );
	if ( all == NULL || fx == NULL || fy == NULL || force == NULL || damping == NULL || bodies == NULL ||
		 rb_cells_create( &cells, params.radius, rb_forces_cutoff( &forces, max_diameter ), count, &error ) != RB_OK )
	{
		fprintf( stderr, "box2d_replay: error: out of memory for %d disks\n", count );
		return 1;
	}
	for ( int i = 0; i < count; ++i )
	{
		all[i] = i;
	}
	rb_cells_build( &cells, state.x, state.y, count );
	rb_forces_attraction( &forces, &cells, NULL, NULL, &state, all, count, fx, fy, NULL, NULL );
	double dt = checkpoint.dt;
	int substeps = rb_box2d_substep_count( &params, dt );
	rbFlow flow = rb_flow_make( &params );
	rbFlowState flow_state = rb_flow_state( &flow, checkpoint.time + 0.5 * dt );
	for ( int i = 0; i < count; ++i )
	{
		rb_box2d_drive( &flow_state, dt / substeps, state.x[i], state.y[i], state.mass[i], fx[i], fy[i], force + i,
						damping + i );
	}

	rbTaskPool* pool = NULL;
	if ( own == false && rb_tasks_create( &pool, threads, &error ) != RB_OK )
	{
		return rb_replay_fail( &error );
	}
	b2WorldDef tasks = { .workerCount = workers };
	if ( pool != NULL )
	{
		tasks.enqueueTask = rb_tasks_enqueue;
		tasks.finishTask = rb_tasks_finish;
		tasks.userTaskContext = pool;
	}
	else if ( timed )
	{
		tasks.enqueueTask = rb_replay_enqueue;
		tasks.finishTask = rb_replay_finish;
	}
	b2WorldId world = rb_box2d_world_create( &params, &state, NULL, &tasks, bodies );
	double seconds = 0.0;
	double profile[RB_REPLAY_FIELD_COUNT] = { 0 };
	for ( int s = 0; s < steps; ++s )
	{
		for ( int i = 0; i < count; ++i )
		{
			if ( b2Body_IsAwake( bodies[i] ) )
			{
				b2Body_SetLinearDamping( bodies[i], damping[i] );
				b2Body_ApplyForceToCenter( bodies[i], force[i], false );
			}
		}
		double started = rb_engine_clock();
		b2World_Step( world, (float)dt, substeps );
		seconds += rb_engine_clock() - started;
		b2Profile step_profile = b2World_GetProfile( world );
		const float* fields = (const float*)&step_profile;
		for ( size_t f = 0; f < RB_REPLAY_FIELD_COUNT; ++f )
		{
			profile[f] += fields[f];
		}
	}
	int awake = b2World_GetAwakeBodyCount( world );
	b2Counters counters = b2World_GetCounters( world );

	printf( "{\"mode\": \"%s\", \"threads\": %d, \"workers\": %d, \"bodies\": %d, \"awake\": %d, \"steps\": %d, "
			"\"dt\": %g, \"substeps\": %d, \"seconds\": %.6f, \"task_seconds\": %.6f, \"tasks\": %lld",
			timed ? "tasks" : own ? "box2d" : "pool", threads, workers, count, awake, steps, dt, substeps, seconds,
			rb_replay_task_seconds, rb_replay_task_count );
	for ( size_t f = 0; f < RB_REPLAY_FIELD_COUNT; ++f )
	{
		printf( ", \"%s_ms\": %.3f", rb_replay_fields[f], profile[f] );
	}
	// The contacts of each graph colour after the last step; the last colour is Box2D's overflow,
	// solved on one thread.
	printf( ", \"colors\": [" );
	for ( int c = 0; c < (int)( sizeof( counters.colorCounts ) / sizeof( int ) ); ++c )
	{
		printf( "%s%d", c == 0 ? "" : ", ", counters.colorCounts[c] );
	}
	// Box2D's own allocations (its int counter, read unsigned: the dish passes 2 GiB) and step
	// arena, and the process's peak resident memory: the memory breakdown of docs/performance.md.
	printf( "], \"islands\": %d, \"contacts\": %d, \"box2d_bytes\": %u, \"arena_bytes\": %u, \"peak_rss_kb\": %ld}\n",
			counters.islandCount, counters.contactCount, (unsigned)counters.byteCount, (unsigned)counters.stackUsed,
			rb_replay_peak_rss_kb() );

	b2DestroyWorld( world );
	rb_tasks_destroy( pool );
	rb_cells_destroy( &cells );
	rb_particles_destroy( &state );
	free( all );
	free( fx );
	free( fy );
	free( force );
	free( damping );
	free( bodies );
	return 0;
}
