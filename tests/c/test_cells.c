// Unit tests of the cell list against brute-force pair search on random configurations.
#include "cells.h"
#include "forces.h"

#include <gsl/gsl_rng.h>

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include <cmocka.h>

static int compare_int( const void* a, const void* b )
{
	return *(const int*)a - *(const int*)b;
}

static void check_against_brute_force( int count, double extent, double cutoff, unsigned long seed )
{
	gsl_rng* rng = gsl_rng_alloc( gsl_rng_mt19937 );
	gsl_rng_set( rng, seed );
	double* x = malloc( count * sizeof( double ) );
	double* y = malloc( count * sizeof( double ) );
	for ( int i = 0; i < count; ++i )
	{
		// Some points beyond the grid too: they must be clamped into the border cells, not lost.
		x[i] = ( 2.0 * gsl_rng_uniform( rng ) - 1.0 ) * extent * 1.02;
		y[i] = ( 2.0 * gsl_rng_uniform( rng ) - 1.0 ) * extent * 1.02;
	}
	rbCells cells;
	assert_int_equal( rb_cells_create( &cells, extent, cutoff, count, NULL ), RB_OK );
	rb_cells_build( &cells, x, y, count );
	long long pairs = 0;
	for ( int i = 0; i < count; ++i )
	{
		int found[RB_NEIGHBOUR_CAPACITY];
		int n = rb_cells_gather( &cells, x, y, i, cutoff, found, RB_NEIGHBOUR_CAPACITY );
		qsort( found, n, sizeof( int ), compare_int );
		int expected[RB_NEIGHBOUR_CAPACITY];
		int m = 0;
		for ( int j = 0; j < count; ++j )
		{
			double dx = x[j] - x[i], dy = y[j] - y[i];
			if ( j != i && dx * dx + dy * dy < cutoff * cutoff )
			{
				assert_true( m < RB_NEIGHBOUR_CAPACITY );
				expected[m++] = j;
			}
		}
		assert_int_equal( n, m );
		for ( int k = 0; k < n; ++k )
		{
			assert_int_equal( found[k], expected[k] );
		}
		pairs += n;
	}
	// The configurations are dense enough that the comparison is not vacuous.
	assert_true( pairs > count );
	rb_cells_destroy( &cells );
	free( x );
	free( y );
	gsl_rng_free( rng );
}

static void cells_match_brute_force_sparse( void** state )
{
	(void)state;
	check_against_brute_force( 2000, 30.0, 1.3, 1 );
}

static void cells_match_brute_force_dense( void** state )
{
	(void)state;
	check_against_brute_force( 3000, 15.0, 1.3, 2 );
}

static void cells_match_brute_force_small_grid( void** state )
{
	(void)state;
	// A grid of one or two cells per axis exercises the border logic.
	check_against_brute_force( 40, 1.0, 1.3, 3 );
}

static void cells_sort_every_particle_once( void** state )
{
	(void)state;
	double x[5] = { 0.1, -3.0, 2.9, 0.2, 0.1 }, y[5] = { 0.1, -3.0, 2.9, 0.15, 0.1 };
	rbCells cells;
	assert_int_equal( rb_cells_create( &cells, 3.0, 1.0, 5, NULL ), RB_OK );
	rb_cells_build( &cells, x, y, 5 );
	int seen[5] = { 0 };
	int cell_count = cells.side * cells.side;
	assert_int_equal( cells.cell_start[cell_count], 5 );
	for ( int c = 0; c < cell_count; ++c )
	{
		for ( int s = cells.cell_start[c]; s < cells.cell_start[c + 1]; ++s )
		{
			assert_int_equal( cells.particle_cell[cells.cell_particle[s]], c );
			seen[cells.cell_particle[s]] += 1;
		}
	}
	for ( int i = 0; i < 5; ++i )
	{
		assert_int_equal( seen[i], 1 );
	}
	rb_cells_destroy( &cells );
}

// A build over a list holds its members only, found from any point, and a second build over
// another part of the grid leaves nothing of the first: here the left half of the points, then
// the points of the right half whose index is odd.
static void list_builds_hold_their_members_only( void** state )
{
	(void)state;
	enum { count = 3000 };
	double extent = 20.0, cutoff = 1.3;
	gsl_rng* rng = gsl_rng_alloc( gsl_rng_mt19937 );
	gsl_rng_set( rng, 7 );
	static double x[count], y[count];
	for ( int i = 0; i < count; ++i )
	{
		x[i] = ( 2.0 * gsl_rng_uniform( rng ) - 1.0 ) * extent;
		y[i] = ( 2.0 * gsl_rng_uniform( rng ) - 1.0 ) * extent;
	}
	rbCells cells;
	assert_int_equal( rb_cells_create( &cells, extent, cutoff, count, NULL ), RB_OK );
	static int list[count];
	static uint8_t member[count];
	long long pairs = 0;
	for ( int pass = 0; pass < 2; ++pass )
	{
		int listed = 0;
		for ( int i = 0; i < count; ++i )
		{
			member[i] = pass == 0 ? x[i] < 0.0 : ( x[i] >= 0.0 && i % 2 == 1 );
			if ( member[i] )
			{
				list[listed++] = i;
			}
		}
		rb_cells_build_list( &cells, x, y, list, listed );
		for ( int i = 0; i < count; ++i )
		{
			int found[RB_NEIGHBOUR_CAPACITY];
			int n = rb_cells_gather( &cells, x, y, i, cutoff, found, RB_NEIGHBOUR_CAPACITY );
			qsort( found, n, sizeof( int ), compare_int );
			int m = 0;
			for ( int j = 0; j < count; ++j )
			{
				double dx = x[j] - x[i], dy = y[j] - y[i];
				if ( member[j] && j != i && dx * dx + dy * dy < cutoff * cutoff )
				{
					assert_true( m < n );
					assert_int_equal( found[m++], j );
				}
			}
			assert_int_equal( n, m );
			pairs += n;
		}
	}
	assert_true( pairs > 4000 );
	rb_cells_destroy( &cells );
	gsl_rng_free( rng );
}

// Cell k of an axis holds [origin + k size, origin + (k + 1) size): a point on an edge belongs to
// the cell above it, points beyond the grid to its border cells.
static void cells_hold_their_half_open_squares( void** state )
{
	(void)state;
	rbCells cells;
	assert_int_equal( rb_cells_create( &cells, 2.0, 0.5, 6, NULL ), RB_OK ); // 8 x 8 cells from -2
	double x[6] = { -2.0, -1.5, 0.0, 1.9999, 2.0, -7.0 };
	double y[6] = { -2.0, -1.4999, 0.5, 1.5, 9.0, -2.5 };
	int column[6] = { 0, 1, 4, 7, 7, 0 }, row[6] = { 0, 1, 5, 7, 7, 0 };
	rb_cells_build( &cells, x, y, 6 );
	for ( int i = 0; i < 6; ++i )
	{
		assert_int_equal( cells.particle_cell[i], row[i] * cells.side + column[i] );
	}
	rb_cells_destroy( &cells );
}

int main( void )
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test( cells_match_brute_force_sparse ),
		cmocka_unit_test( cells_hold_their_half_open_squares ),
		cmocka_unit_test( list_builds_hold_their_members_only ),
		cmocka_unit_test( cells_match_brute_force_dense ),
		cmocka_unit_test( cells_match_brute_force_small_grid ),
		cmocka_unit_test( cells_sort_every_particle_once ),
	};
	return cmocka_run_group_tests( tests, NULL, NULL );
}
