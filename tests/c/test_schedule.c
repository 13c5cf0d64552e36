// The run's time grid: frames at their exact times, every step within its bounds, and the
// front advancing at most run.front_step per step (R_s from the analytic law of flow.h).
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "params.h"
#include "run.h"

#include <math.h>

static rbFlow make_flow( void )
{
	rbParams params = rb_params_default();
	return rb_flow_make( &params );
}

static void check_schedule( const rbScheduleDef* def, const rbSchedule* schedule, const rbFlow* flow )
{
	assert_int_equal( schedule->frame_count, def->frame_count );
	assert_int_equal( schedule->frame_steps[0], 0 );
	assert_int_equal( schedule->frame_steps[def->frame_count - 1], schedule->step_count );
	assert_true( schedule->times[0] == def->t_start );
	assert_true( schedule->times[schedule->step_count] == def->t_end );
	for ( int k = 0; k < def->frame_count; ++k )
	{
		double fraction = (double)k / ( def->frame_count - 1 );
		double expected = def->log_spacing ? def->t_start * pow( def->t_end / def->t_start, fraction )
										   : def->t_start + fraction * ( def->t_end - def->t_start );
		assert_true( fabs( schedule->times[schedule->frame_steps[k]] - expected ) <= 1e-9 * expected );
		if ( k > 0 )
		{
			assert_true( schedule->frame_steps[k] > schedule->frame_steps[k - 1] );
		}
	}
	for ( long long n = 0; n < schedule->step_count; ++n )
	{
		double t0 = schedule->times[n], t1 = schedule->times[n + 1];
		assert_true( t1 > t0 );
		assert_true( t1 - t0 <= def->dt_max * ( 1.0 + 1e-9 ) );
		if ( def->front_step > 0.0 )
		{
			double advance = rb_flow_front_radius( flow, t1 ) - rb_flow_front_radius( flow, t0 );
			assert_true( advance <= def->front_step * ( 1.0 + 1e-9 ) );
		}
	}
}

static void fixed_steps_land_on_every_frame( void** state )
{
	(void)state;
	rbFlow flow = make_flow();
	for ( int log_spacing = 0; log_spacing <= 1; ++log_spacing )
	{
		rbScheduleDef def = { .t_start = 0.52, .t_end = 129.0, .frame_count = 60, .log_spacing = log_spacing,
							  .dt_max = 0.1, .front_step = 0.0 };
		rbSchedule schedule;
		rbError error;
		assert_int_equal( rb_run_schedule_build( &def, &flow, &schedule, &error ), RB_OK );
		check_schedule( &def, &schedule, &flow );
		// Equal steps no longer than dt between frames: at most one step more per frame than t/dt.
		long long fewest = (long long)ceil( ( def.t_end - def.t_start ) / def.dt_max );
		assert_true( schedule.step_count >= fewest && schedule.step_count <= fewest + def.frame_count );
		rb_run_schedule_destroy( &schedule );
	}
}

static void front_steps_bound_the_advance_and_lengthen_later( void** state )
{
	(void)state;
	rbFlow flow = make_flow();
	rbScheduleDef def = { .t_start = 0.52, .t_end = 800.0, .frame_count = 200, .log_spacing = true,
						  .dt_max = 0.5, .front_step = 0.07 };
	rbSchedule schedule;
	rbError error;
	assert_int_equal( rb_run_schedule_build( &def, &flow, &schedule, &error ), RB_OK );
	check_schedule( &def, &schedule, &flow );
	// U falls as t^(-1/4): the last steps are longer than the first, and the front crosses
	// R_s(t_end) in about R_s(t_end) / front_step steps (plus one partial step per frame).
	long long last = schedule.step_count - 1;
	assert_true( schedule.times[last + 1] - schedule.times[last] > 3.0 * ( schedule.times[1] - schedule.times[0] ) );
	double crossing = rb_flow_front_radius( &flow, def.t_end ) / def.front_step;
	assert_true( schedule.step_count >= (long long)crossing );
	assert_true( schedule.step_count <= (long long)crossing + def.frame_count + 1 );
	rb_run_schedule_destroy( &schedule );
}

int main( void )
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test( fixed_steps_land_on_every_frame ),
		cmocka_unit_test( front_steps_bound_the_advance_and_lengthen_later ),
	};
	return cmocka_run_group_tests( tests, NULL, NULL );
}
