// Unit tests of the box2d engine's resting disks out of Box2D (box2d.disable_resting): which
// disks start out, and how far taking them out moves a run from the exact one; and of its
// front, which must sweep exactly the disks inside it, searched in its ring only.
#include "engine.h"
#include "flow.h"
#include "params.h"
#include "particles.h"
#include "tasks.h"

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

static const rbEngineClass* box2d( void )
{
	const rbEngineClass* engine_class = rb_engine_find( "box2d" );
	assert_non_null( engine_class );
	return engine_class;
}

// Unit disks at rest at the given centres (d), in a dish of R_sys = 20 d.
static void make_disks( rbParticles* particles, int count, const double ( *centre )[2] )
{
	assert_int_equal( rb_particles_create( particles, count, NULL ), RB_OK );
	for ( int i = 0; i < count; ++i )
	{
		particles->x[i] = centre[i][0];
		particles->y[i] = centre[i][1];
		particles->diameter[i] = 1.0;
		particles->mass[i] = 1.0;
	}
}

static rbParams test_params( bool disable_resting )
{
	rbParams params = rb_params_default();
	params.radius = 20.0;
	params.disable_resting = disable_resting;
	return params;
}

// Steps from t_start to t_end under the model's flow at each step's midpoint, as the run does.
static void run( rbEngine* engine, const rbParams* params, double t_start, double t_end, double dt )
{
	rbFlow flow = rb_flow_make( params );
	rbError error;
	for ( double t = t_start; t < t_end - 1e-12; t += dt )
	{
		rbFlowState state = rb_flow_state( &flow, t + 0.5 * dt );
		assert_int_equal( box2d()->step( engine, &state, t, dt, &error ), RB_OK );
	}
}

static rbEngine* create( const rbParams* params, const rbParticles* particles, rbTaskPool* pool )
{
	rbEngineDef def = { .params = params, .initial = particles, .dt = 0.1, .thread_count = 1, .pool = pool };
	rbEngine* engine = NULL;
	rbError error;
	assert_int_equal( box2d()->create( &def, &engine, &error ), RB_OK );
	return engine;
}

// Far ahead of the front (R_s is a few d here), a disk with no neighbour within the attraction
// range starts out of Box2D; a pair 0.05 d apart (range 0.1 d) attracts and stays in, and so
// does a lone disk against the wall or a moving one.
static void only_disks_nothing_acts_on_start_out( void** state )
{
	(void)state;
	rbTaskPool* pool = NULL;
	assert_int_equal( rb_tasks_create( &pool, 1, NULL ), RB_OK );
	rbParams params = test_params( true );
	const double centre[][2] = { { -12.0, 0.0 }, { 12.0, 0.0 }, { 13.05, 0.0 }, { 0.0, 19.5 }, { 0.0, -12.0 },
								 { 12.0, 12.0 } };
	rbParticles particles;
	make_disks( &particles, 6, centre );
	particles.vx[4] = 0.01;
	rbEngine* engine = create( &params, &particles, pool );
	box2d()->read_state( engine, &particles );
	const bool out[] = { true, false, false, false, false, true };
	for ( int i = 0; i < 6; ++i )
	{
		assert_int_equal( ( particles.flags[i] & RB_PARTICLE_DISABLED ) != 0, out[i] );
	}
	box2d()->destroy( engine );
	rb_particles_destroy( &particles );
	rb_tasks_destroy( pool );
}

// A disk drifts toward a lone disk that started out of Box2D: the lone disk comes back when
// the other comes within range and is pulled, and the pair, taken out again once at rest, ends
// within the rest criterion's bound of the exact run (no sleep, nothing taken out).
static void a_lone_disk_comes_back_when_a_neighbour_arrives( void** state )
{
	(void)state;
	rbTaskPool* pool = NULL;
	assert_int_equal( rb_tasks_create( &pool, 1, NULL ), RB_OK );
	const double centre[][2] = { { 10.0, 0.0 }, { 11.4, 0.0 } };
	double final[2][2][2];
	for ( int option = 0; option < 2; ++option )
	{
		rbParams params = test_params( option == 1 );
		params.sleep = option == 1; // the exact dynamics to compare with: no sleep, nothing out
		rbParticles particles;
		make_disks( &particles, 2, centre );
		// The drag (c = 1.7 k tau / d at t = 1 tau) stops it after about 0.6 d: past the 0.4 d gap.
		particles.vx[1] = -1.0;
		rbEngine* engine = create( &params, &particles, pool );
		box2d()->read_state( engine, &particles );
		assert_int_equal( ( particles.flags[0] & RB_PARTICLE_DISABLED ) != 0, option == 1 );
		run( engine, &params, 1.0, 6.0, 0.1 );
		box2d()->read_state( engine, &particles );
		// It came back and was pulled (the pair, at rest by the end, may be out again).
		assert_true( particles.x[0] < centre[0][0] - 0.05 );
		for ( int i = 0; i < 2; ++i )
		{
			final[option][i][0] = particles.x[i];
			final[option][i][1] = particles.y[i];
		}
		// The pair has met: in contact, held by the attraction.
		assert_true( fabs( particles.x[1] - particles.x[0] ) < 1.0 + params.attraction_range );
		box2d()->destroy( engine );
		rb_particles_destroy( &particles );
	}
	// Once out, a disk that moved slower than v_sleep for RB_BOX2D_TIME_TO_REST would still have
	// drifted at most v_sleep m / c under the drag c (the drag's decay; c falls with t, so take it
	// at the end): the bound of the approximation. Box2D's own sleep makes the same kind of error.
	rbParams params = test_params( true );
	rbFlow flow = rb_flow_make( &params );
	double bound = params.sleep_velocity * 1.0 / rb_flow_drag_coefficient( &flow, 6.0 );
	for ( int i = 0; i < 2; ++i )
	{
		assert_true( fabs( final[1][i][0] - final[0][i][0] ) < bound );
		assert_float_equal( final[1][i][1], final[0][i][1], 1e-6 );
	}
	rb_tasks_destroy( pool );
}

// The front sweeps, at each step, exactly the disks inside its circle at the step's start, as a
// test of every disk would: the engine searches only the ring the unswept disks can have reached
// since the last step, so a seventh of the disks here rush inward at 20 d/tau (2 d a step, more
// than a cell; almost no drag) while the front grows by 0.3 d a step. With and without the disks
// at rest taken out of Box2D (on this lattice nothing attracts them: they start out).
static void the_front_sweeps_exactly_the_disks_inside_it( void** state )
{
	(void)state;
	rbTaskPool* pool = NULL;
	assert_int_equal( rb_tasks_create( &pool, 1, NULL ), RB_OK );
	static double centre[1024][2];
	int count = 0;
	for ( double x = -18.0; x <= 18.0; x += 1.5 )
	{
		for ( double y = -18.0; y <= 18.0; y += 1.5 )
		{
			if ( x * x + y * y < 18.5 * 18.5 )
			{
				centre[count][0] = x + 0.01 * ( count % 5 );
				centre[count][1] = y;
				count += 1;
			}
		}
	}
	for ( int option = 0; option < 2; ++option )
	{
		rbParams params = test_params( option == 1 );
		rbParticles particles;
		make_disks( &particles, count, centre );
		for ( int i = 0; i < count; i += 7 )
		{
			double r = hypot( particles.x[i], particles.y[i] );
			particles.vx[i] = r > 0.0 ? -20.0 * particles.x[i] / r : 0.0;
			particles.vy[i] = r > 0.0 ? -20.0 * particles.y[i] / r : 0.0;
		}
		rbEngine* engine = create( &params, &particles, pool );
		static uint8_t was_swept[1024];
		memset( was_swept, 0, sizeof( was_swept ) );
		int swept = 0;
		rbError error;
		for ( int k = 0; k < 50; ++k )
		{
			box2d()->read_state( engine, &particles );
			rbFlowState flow = { .front_radius = 1.0 + 0.3 * k, .drag_coefficient = 0.001, .drag_radius = INFINITY };
			static double x0[1024], y0[1024];
			memcpy( x0, particles.x, (size_t)count * sizeof( double ) );
			memcpy( y0, particles.y, (size_t)count * sizeof( double ) );
			assert_int_equal( box2d()->step( engine, &flow, 1.0 + 0.1 * k, 0.1, &error ), RB_OK );
			box2d()->read_state( engine, &particles );
			double front = flow.front_radius;
			swept = 0;
			for ( int i = 0; i < count; ++i )
			{
				bool now = ( particles.flags[i] & RB_PARTICLE_SWEPT ) != 0;
				assert_int_equal( now, was_swept[i] || x0[i] * x0[i] + y0[i] * y0[i] < front * front );
				was_swept[i] = now;
				swept += now;
			}
		}
		assert_true( 0 < swept && swept < count );
		box2d()->destroy( engine );
		rb_particles_destroy( &particles );
	}
	rb_tasks_destroy( pool );
}

int main( void )
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test( only_disks_nothing_acts_on_start_out ),
		cmocka_unit_test( a_lone_disk_comes_back_when_a_neighbour_arrives ),
		cmocka_unit_test( the_front_sweeps_exactly_the_disks_inside_it ),
	};
	return cmocka_run_group_tests( tests, NULL, NULL );
}
