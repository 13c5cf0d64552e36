// Unit tests of the attraction law and the implicit drag update (forces.h).
#include "cells.h"
#include "forces.h"
#include "particles.h"

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

// Two unit disks at the given surface gap along x under def; returns the force on disk 0.
static void pair_force_with( const rbForceDef* law, double gap, double* fx, double* fy )
{
	rbParticles particles;
	assert_int_equal( rb_particles_create( &particles, 2, NULL ), RB_OK );
	particles.diameter[0] = particles.diameter[1] = 1.0;
	particles.x[0] = -0.5 * ( 1.0 + gap );
	particles.x[1] = 0.5 * ( 1.0 + gap );
	rbForceDef def = *law;
	rbCells cells;
	assert_int_equal( rb_cells_create( &cells, 5.0, rb_forces_cutoff( &def, 1.0 ), 2, NULL ), RB_OK );
	rb_cells_build( &cells, particles.x, particles.y, 2 );
	int list[2] = { 0, 1 };
	double f_x[2], f_y[2];
	rb_forces_attraction( &def, &cells, NULL, NULL, &particles, list, 2, f_x, f_y, NULL, NULL );
	// Newton's third law holds pair by pair.
	assert_float_equal( f_x[0], -f_x[1], 1e-15 );
	*fx = f_x[0];
	*fy = f_y[0];
	rb_cells_destroy( &cells );
	rb_particles_destroy( &particles );
}

static void pair_force( double gap, double* fx, double* fy )
{
	rbForceDef def = rb_forces_default();
	pair_force_with( &def, gap, fx, fy );
}

static rbForceDef harmonic( double attraction, double range )
{
	rbForceDef def = rb_forces_default();
	def.law = RB_ATTRACTION_HARMONIC;
	def.attraction = attraction;
	def.range = range;
	return def;
}

static void attraction_acts_below_the_range( void** state )
{
	(void)state;
	double fx, fy;
	pair_force( 0.05, &fx, &fy );
	// Disk 0 sits left of disk 1: the attraction k = 1 pulls it along +x.
	assert_float_equal( fx, 1.0, 1e-12 );
	assert_float_equal( fy, 0.0, 1e-12 );
}

static void attraction_vanishes_beyond_the_range( void** state )
{
	(void)state;
	double fx, fy;
	pair_force( 0.11, &fx, &fy );
	assert_float_equal( fx, 0.0, 0.0 );
	assert_float_equal( fy, 0.0, 0.0 );
}

static void attraction_includes_contact( void** state )
{
	(void)state;
	double fx, fy;
	pair_force( -0.01, &fx, &fy );
	assert_float_equal( fx, 1.0, 1e-12 );
}

// The harmonic law F = 2 A (1 - g / r_c) at gaps where it is easy by hand (A = 1.5, r_c = 0.2):
// 2 A = 3 at contact and overlap, 3 (1 - 0.25) = 2.25 at g = 0.05, 1.5 at g = r_c / 2, 0 from r_c on.
static void harmonic_attraction_is_linear_in_the_gap( void** state )
{
	(void)state;
	rbForceDef def = harmonic( 1.5, 0.2 );
	const double cases[][2] = { { -0.01, 3.0 }, { 0.0, 3.0 }, { 0.05, 2.25 }, { 0.1, 1.5 }, { 0.15, 0.75 },
								{ 0.2, 0.0 }, { 0.25, 0.0 } };
	for ( size_t c = 0; c < sizeof( cases ) / sizeof( cases[0] ); ++c )
	{
		double fx, fy;
		pair_force_with( &def, cases[c][0], &fx, &fy );
		assert_float_equal( fx, cases[c][1], 1e-12 );
		assert_float_equal( fy, 0.0, 1e-12 );
	}
}

// Pulling a touching pair out of range costs the same work under both laws, A r_c: the
// midpoint rule on the pair force, exact for a force linear on every cell.
static void both_laws_do_the_same_work_of_separation( void** state )
{
	(void)state;
	const double attraction = 1.5, range = 0.2;
	rbForceDef constant = rb_forces_default();
	constant.attraction = attraction;
	constant.range = range;
	rbForceDef linear = harmonic( attraction, range );
	const int steps = 300; // h = 0.001: r_c = 200 h falls between two midpoints
	double h = 0.3 / steps, work_constant = 0.0, work_harmonic = 0.0;
	for ( int n = 0; n < steps; ++n )
	{
		double gap = ( n + 0.5 ) * h, fx, fy;
		pair_force_with( &constant, gap, &fx, &fy );
		work_constant += fx * h;
		pair_force_with( &linear, gap, &fx, &fy );
		work_harmonic += fx * h;
	}
	assert_float_equal( work_constant, attraction * range, 1e-9 );
	assert_float_equal( work_harmonic, attraction * range, 1e-9 );
}

static void attraction_sums_over_neighbours_and_records_them( void** state )
{
	(void)state;
	// A disk at the origin with neighbours at gap 0.05 on +x and +y, and one at gap 0.5 on -x.
	rbParticles particles;
	assert_int_equal( rb_particles_create( &particles, 4, NULL ), RB_OK );
	for ( int i = 0; i < 4; ++i )
	{
		particles.diameter[i] = 1.0;
	}
	particles.x[1] = 1.05;
	particles.y[2] = 1.05;
	particles.x[3] = -1.5;
	rbForceDef def = rb_forces_default();
	rbCells cells;
	assert_int_equal( rb_cells_create( &cells, 5.0, rb_forces_cutoff( &def, 1.0 ), 4, NULL ), RB_OK );
	rb_cells_build( &cells, particles.x, particles.y, 4 );
	int list[2] = { 0, 1 };
	double fx[4] = { 0 }, fy[4] = { 0 };
	uint8_t flag[4] = { 0 };
	int recorded[4] = { -1, -1, -1, -1 };
	rbInRange in_range = { .flag = flag, .list = recorded };
	rb_forces_attraction( &def, &cells, NULL, NULL, &particles, list, 1, fx, fy, &in_range, NULL );
	assert_float_equal( fx[0], 1.0, 1e-12 );
	assert_float_equal( fy[0], 1.0, 1e-12 );
	assert_int_equal( in_range.count, 2 );
	assert_int_equal( recorded[0], 1 );
	assert_int_equal( recorded[1], 2 );
	assert_int_equal( flag[1], 1 );
	assert_int_equal( flag[2], 1 );
	assert_int_equal( flag[3], 0 );

	// Each disk is recorded once, whichever pair finds it first, and skipped ones never: disk 1
	// (skipped) attracts disk 0, already recorded by neither, and disk 0 attracts 1 and 2.
	memset( flag, 0, sizeof( flag ) );
	uint8_t skip[4] = { 0, 1, 0, 0 };
	in_range = ( rbInRange ){ .skip = skip, .flag = flag, .list = recorded };
	rb_forces_attraction( &def, &cells, NULL, NULL, &particles, list, 2, fx, fy, &in_range, NULL );
	assert_int_equal( in_range.count, 2 );
	assert_int_equal( recorded[0], 2 );
	assert_int_equal( recorded[1], 0 );
	assert_int_equal( flag[1], 0 );
	rb_cells_destroy( &cells );
	rb_particles_destroy( &particles );
}

static void drag_update_is_backward_euler( void** state )
{
	(void)state;
	// v' (1 + h c / m) = v + h (f + c u) / m, solved by hand for v = 1, f = 0.5, u = 2, c = 3, m = 2, h = 0.1:
	// v' = (1 + 0.1 (0.5 + 6) / 2) / (1 + 0.15) = 1.325 / 1.15.
	assert_float_equal( rb_forces_drag_update( 1.0, 0.5, 2.0, 3.0, 2.0, 0.1 ), 1.325 / 1.15, 1e-15 );
}

static void drag_relaxes_to_terminal_velocity( void** state )
{
	(void)state;
	// m dv/dt = f - c (v - u) has the fixed point u + f / c for any step, even c h / m >> 1,
	// and from rest reaches it as 1 - (1 + h c / m)^-n.
	double c = 2.0, m = 0.5, h = 1.0, f = 1.0, u = 0.25;
	double v = 0.0;
	for ( int n = 1; n <= 5; ++n )
	{
		v = rb_forces_drag_update( v, f, u, c, m, h );
		double expected = ( u + f / c ) * ( 1.0 - pow( 1.0 + h * c / m, -n ) );
		assert_float_equal( v, expected, 1e-12 );
	}
	for ( int n = 0; n < 200; ++n )
	{
		v = rb_forces_drag_update( v, f, u, c, m, h );
	}
	assert_float_equal( v, u + f / c, 1e-12 );
}

static void max_overlap_finds_the_deepest_pair( void** state )
{
	(void)state;
	rbParticles particles;
	assert_int_equal( rb_particles_create( &particles, 3, NULL ), RB_OK );
	particles.diameter[0] = 1.0;
	particles.diameter[1] = 0.8;
	particles.diameter[2] = 1.2;
	particles.x[1] = 0.88; // overlap 0.9 - 0.88 = 0.02
	particles.x[2] = -1.09; // overlap 1.1 - 1.09 = 0.01
	rbCells cells;
	assert_int_equal( rb_cells_create( &cells, 5.0, 1.2, 3, NULL ), RB_OK );
	rb_cells_build( &cells, particles.x, particles.y, 3 );
	assert_float_equal( rb_forces_max_overlap( &cells, &particles, NULL ), 0.02, 1e-12 );
	rb_cells_destroy( &cells );
	rb_particles_destroy( &particles );
}

int main( void )
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test( attraction_acts_below_the_range ),
		cmocka_unit_test( attraction_vanishes_beyond_the_range ),
		cmocka_unit_test( attraction_includes_contact ),
		cmocka_unit_test( harmonic_attraction_is_linear_in_the_gap ),
		cmocka_unit_test( both_laws_do_the_same_work_of_separation ),
		cmocka_unit_test( attraction_sums_over_neighbours_and_records_them ),
		cmocka_unit_test( drag_update_is_backward_euler ),
		cmocka_unit_test( drag_relaxes_to_terminal_velocity ),
		cmocka_unit_test( max_overlap_finds_the_deepest_pair ),
	};
	return cmocka_run_group_tests( tests, NULL, NULL );
}
