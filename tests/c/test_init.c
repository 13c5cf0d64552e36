// Unit tests of the initial state: overlap-free, inside the wall, at phi_init, reproducible,
// and numbered along space so that neighbours sit near each other in memory.
#include "init.h"

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

static rbParticles build( double radius, double phi_init, unsigned long seed )
{
	rbInitDef def = rb_init_default();
	def.radius = radius;
	def.phi_init = phi_init;
	def.seed = seed;
	rbParticles particles;
	rbInitReport report;
	rbError error;
	assert_int_equal( rb_init_build( &def, &particles, &report, &error ), RB_OK );
	return particles;
}

static void init_is_overlap_free_inside_the_wall_at_phi_init( void** state )
{
	(void)state;
	double radius = 30.0, phi_init = 0.4;
	rbParticles p = build( radius, phi_init, 7 );
	double area = 0.0, deepest = 0.0;
	for ( int i = 0; i < p.count; ++i )
	{
		area += 0.25 * M_PI * p.diameter[i] * p.diameter[i];
		assert_true( hypot( p.x[i], p.y[i] ) <= radius - 0.5 * p.diameter[i] + 1e-12 );
		for ( int j = i + 1; j < p.count; ++j )
		{
			double overlap = 0.5 * ( p.diameter[i] + p.diameter[j] ) - hypot( p.x[i] - p.x[j], p.y[i] - p.y[j] );
			deepest = fmax( deepest, overlap );
		}
	}
	// The relaxation's tolerance is 1e-4 d.
	assert_true( deepest <= 1.0e-4 );
	// One disk more or less than the exact target: phi within one disk's share.
	assert_true( fabs( area / ( M_PI * radius * radius ) - phi_init ) < 1.5 / ( radius * radius ) );
	rb_particles_destroy( &p );
}

static void init_same_seed_same_state( void** state )
{
	(void)state;
	rbParticles a = build( 20.0, 0.3, 3 ), b = build( 20.0, 0.3, 3 ), c = build( 20.0, 0.3, 4 );
	assert_int_equal( a.count, b.count );
	assert_memory_equal( a.x, b.x, (size_t)a.count * sizeof( double ) );
	assert_memory_equal( a.y, b.y, (size_t)a.count * sizeof( double ) );
	assert_memory_equal( a.diameter, b.diameter, (size_t)a.count * sizeof( double ) );
	assert_true( c.count != a.count || memcmp( a.x, c.x, (size_t)a.count * sizeof( double ) ) != 0 );
	rb_particles_destroy( &a );
	rb_particles_destroy( &b );
	rb_particles_destroy( &c );
}

static void init_numbers_neighbours_consecutively( void** state )
{
	(void)state;
	// Drawn in random order, consecutive disks would be about 0.9 R_sys = 54 d apart on average.
	double radius = 60.0;
	rbParticles p = build( radius, 0.3, 1 );
	double sum = 0.0;
	for ( int i = 1; i < p.count; ++i )
	{
		sum += hypot( p.x[i] - p.x[i - 1], p.y[i] - p.y[i - 1] );
	}
	double mean = sum / ( p.count - 1 );
	// Along a Hilbert curve of one-diameter cells the step is about the spacing of disks (1.6 d
	// at phi = 0.3), with rare longer jumps between empty cells.
	assert_true( mean < 3.0 );
	rb_particles_destroy( &p );
}

int main( void )
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test( init_is_overlap_free_inside_the_wall_at_phi_init ),
		cmocka_unit_test( init_same_seed_same_state ),
		cmocka_unit_test( init_numbers_neighbours_consecutively ),
	};
	return cmocka_run_group_tests( tests, NULL, NULL );
}
