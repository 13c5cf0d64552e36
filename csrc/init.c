// Initial state: GSL draws diameters and uniform positions in the disk; a Jacobi relaxation
// then pushes overlapping pairs apart until no overlap exceeds the tolerance, and the disks are
// renumbered along a Hilbert curve.
#include "init.h"

#include "cells.h"
#include "forces.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_sort.h>

#include <assert.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RB_INIT_TOLERANCE 1.0e-4 // relaxation target: no overlap deeper than this [d]
#define RB_INIT_MAX_ITERATIONS 20000
#define RB_INIT_MIN_RANGE 512 // fewest disks per block of a relaxation sweep

// The defaults are the parameters' (params.c), the one place they are written.
rbInitDef rb_init_default( void )
{
	rbParams params = rb_params_default();
	return rb_init_make( &params );
}

rbInitDef rb_init_make( const rbParams* params )
{
	rbInitDef def = {
		.radius = params->radius,
		.phi_init = params->phi_init,
		.polydispersity = params->polydispersity,
		.mass = params->mass,
		.seed = (unsigned long)params->seed,
		.tolerance = RB_INIT_TOLERANCE,
		.max_iterations = RB_INIT_MAX_ITERATIONS,
	};
	return def;
}

// Draws diameters until their total area is nearest to phi_init pi R^2; returns the count.
static int rb_init_diameters( const rbInitDef* def, gsl_rng* rng, double** diameters )
{
	double target = def->phi_init * def->radius * def->radius; // sum of d^2 / 4 over pi
	double mean_square = 1.0 + def->polydispersity * def->polydispersity / 3.0;
	int capacity = (int)( 1.2 * 4.0 * target / mean_square ) + 16;
	double* d = malloc( (size_t)capacity * sizeof( double ) );
	if ( d == NULL )
	{
		return -1;
	}
	double area = 0.0;
	int count = 0;
	for ( ;; )
	{
		double next = gsl_ran_flat( rng, 1.0 - def->polydispersity, 1.0 + def->polydispersity );
		double next_area = 0.25 * next * next;
		if ( area + next_area > target && ( area + next_area - target ) > ( target - area ) )
		{
			break;
		}
		if ( count == capacity )
		{
			capacity *= 2;
			double* grown = realloc( d, (size_t)capacity * sizeof( double ) );
			if ( grown == NULL )
			{
				free( d );
				return -1;
			}
			d = grown;
		}
		d[count++] = next;
		area += next_area;
		if ( area >= target )
		{
			break;
		}
	}
	*diameters = d;
	return count;
}

// Keeps the disk inside the wall: |x| <= R - d/2.
static void rb_init_confine( double radius, double diameter, double* x, double* y )
{
	double limit = radius - 0.5 * diameter;
	double r = sqrt( *x * *x + *y * *y );
	if ( r > limit )
	{
		*x *= limit / r;
		*y *= limit / r;
	}
}

// Position along a Hilbert curve on a 2^order x 2^order grid (cells x, y in [0, 2^order)).
static double rb_init_hilbert_key( unsigned order, unsigned x, unsigned y )
{
	unsigned long long key = 0;
	for ( unsigned s = 1u << ( order - 1 ); s > 0; s >>= 1 )
	{
		unsigned rx = ( x & s ) > 0, ry = ( y & s ) > 0;
		key += (unsigned long long)s * s * ( ( 3 * rx ) ^ ry );
		if ( ry == 0 )
		{
			if ( rx == 1 )
			{
				x = s - 1 - ( x & ( s - 1 ) ) + ( x & ~( s - 1 ) );
				y = s - 1 - ( y & ( s - 1 ) ) + ( y & ~( s - 1 ) );
			}
			unsigned swap = x;
			x = y;
			y = swap;
		}
	}
	return (double)key;
}

// Numbers the disks along a Hilbert curve of cells about one diameter wide. Neighbours in space
// are then near in every per-disk array (ours and Box2D's, which keeps creation order), which
// keeps the contact solver and the cell-list loops in cache. A relabelling: no physics changes.
static rbStatus rb_init_order( double radius, rbParticles* particles, rbError* error )
{
	int count = particles->count;
	unsigned order = 1;
	while ( ( 1u << order ) < 2.0 * radius && order < 20 )
	{
		++order;
	}
	double cell = 2.0 * radius / (double)( 1u << order );
	double* key = malloc( (size_t)count * sizeof( double ) );
	size_t* permutation = malloc( (size_t)count * sizeof( size_t ) );
	double* scratch = malloc( (size_t)count * sizeof( double ) );
	if ( key == NULL || permutation == NULL || scratch == NULL )
	{
		free( key );
		free( permutation );
		free( scratch );
		return rb_error_set( error, RB_ERR_RUNTIME, "init: error: out of memory for the spatial ordering" );
	}
	unsigned last = ( 1u << order ) - 1;
	for ( int i = 0; i < count; ++i )
	{
		double cx = floor( ( particles->x[i] + radius ) / cell ), cy = floor( ( particles->y[i] + radius ) / cell );
		unsigned ux = cx < 0.0 ? 0 : cx > last ? last : (unsigned)cx;
		unsigned uy = cy < 0.0 ? 0 : cy > last ? last : (unsigned)cy;
		key[i] = rb_init_hilbert_key( order, ux, uy );
	}
	gsl_sort_index( permutation, key, 1, (size_t)count );
	double* arrays[] = { particles->x, particles->y, particles->diameter, particles->mass };
	for ( size_t a = 0; a < sizeof( arrays ) / sizeof( arrays[0] ); ++a )
	{
		for ( int i = 0; i < count; ++i )
		{
			scratch[i] = arrays[a][permutation[i]];
		}
		memcpy( arrays[a], scratch, (size_t)count * sizeof( double ) );
	}
	free( key );
	free( permutation );
	free( scratch );
	return RB_OK;
}

typedef struct rbRelaxTask
{
	const rbCells* cells;
	const rbParticles* particles;
	double reach; // the largest diameter [d]
	double* shift_x;
	double* shift_y;
} rbRelaxTask;

// One Jacobi sweep's shifts for disks [start, end): half of each overlap, away from the partner.
static void rb_init_relax_block( int start, int end, uint32_t block, void* context )
{
	(void)block;
	const rbRelaxTask* task = context;
	const rbParticles* particles = task->particles;
	for ( int i = start; i < end; ++i )
	{
		int neighbours[RB_NEIGHBOUR_CAPACITY];
		int found =
			rb_cells_gather( task->cells, particles->x, particles->y, i, task->reach, neighbours, RB_NEIGHBOUR_CAPACITY );
		double sx = 0.0, sy = 0.0;
		for ( int n = 0; n < found; ++n )
		{
			int j = neighbours[n];
			double dx = particles->x[i] - particles->x[j], dy = particles->y[i] - particles->y[j];
			double distance = sqrt( dx * dx + dy * dy );
			double overlap = 0.5 * ( particles->diameter[i] + particles->diameter[j] ) - distance;
			if ( overlap <= 0.0 )
			{
				continue;
			}
			if ( distance == 0.0 )
			{
				// Coincident centres: separate along a direction fixed by the indices.
				dx = cos( (double)( i + j ) );
				dy = sin( (double)( i + j ) );
				distance = 1.0;
			}
			sx += 0.55 * overlap * dx / distance;
			sy += 0.55 * overlap * dy / distance;
		}
		task->shift_x[i] = sx;
		task->shift_y[i] = sy;
	}
}

// Draws the diameters and places the disks uniformly in the wall (overlaps and all); returns the
// total disk area over pi [d^2] and the largest diameter [d].
static rbStatus rb_init_place( const rbInitDef* def, rbParticles* particles, double* area, double* max_diameter,
							   rbError* error )
{
	gsl_rng* rng = gsl_rng_alloc( gsl_rng_mt19937 );
	if ( rng == NULL )
	{
		return rb_error_set( error, RB_ERR_RUNTIME, "init: error: cannot allocate the GSL generator" );
	}
	gsl_rng_set( rng, def->seed );

	double* diameters = NULL;
	int count = rb_init_diameters( def, rng, &diameters );
	if ( count <= 0 )
	{
		gsl_rng_free( rng );
		free( diameters );
		return rb_error_set( error, RB_ERR_INPUT,
							 "init: error: system.phi_init: no particle fits (got phi_init = %g, R_sys = %g d)",
							 def->phi_init, def->radius );
	}
	rbStatus status = rb_particles_create( particles, count, error );
	if ( status != RB_OK )
	{
		gsl_rng_free( rng );
		free( diameters );
		return status;
	}

	double mean_square = 0.0;
	*area = 0.0;
	*max_diameter = 0.0;
	for ( int i = 0; i < count; ++i )
	{
		mean_square += diameters[i] * diameters[i];
		*area += 0.25 * diameters[i] * diameters[i];
		*max_diameter = fmax( *max_diameter, diameters[i] );
	}
	mean_square /= count;
	for ( int i = 0; i < count; ++i )
	{
		double d = diameters[i];
		// Uniform in the disk of radius R - d/2: r = sqrt(u) (R - d/2).
		double r = sqrt( gsl_rng_uniform( rng ) ) * ( def->radius - 0.5 * d );
		double theta = 2.0 * M_PI * gsl_rng_uniform( rng );
		particles->x[i] = r * cos( theta );
		particles->y[i] = r * sin( theta );
		particles->diameter[i] = d;
		particles->mass[i] = def->mass * d * d / mean_square;
	}
	free( diameters );
	gsl_rng_free( rng );
	return RB_OK;
}

rbStatus rb_init_build( const rbInitDef* def, rbParticles* particles, rbInitReport* report, rbError* error )
{
	double area = 0.0, max_diameter = 0.0;
	rbStatus status = rb_init_place( def, particles, &area, &max_diameter, error );
	if ( status != RB_OK )
	{
		return status;
	}
	int count = particles->count;
	// Numbered along the curve before the relaxation too: its sweeps gather neighbours through
	// the cell list, and in placement order every gather misses the cache (the 2.3 M disks of
	// params/experiment.ini spent minutes there).
	status = rb_init_order( def->radius, particles, error );
	if ( status != RB_OK )
	{
		rb_particles_destroy( particles );
		return status;
	}

	rbCells cells;
	status = rb_cells_create( &cells, def->radius, max_diameter, count, error );
	if ( status != RB_OK )
	{
		rb_particles_destroy( particles );
		return status;
	}

	// Jacobi sweeps: every disk moves by half of each of its overlaps, away from the partner,
	// a little more than needed (factor 0.55) so that pairs separate instead of creeping.
	double* shift_x = calloc( (size_t)count, sizeof( double ) );
	double* shift_y = calloc( (size_t)count, sizeof( double ) );
	double deepest = INFINITY;
	int iteration = 0;
	for ( ; iteration < def->max_iterations && shift_x != NULL && shift_y != NULL; ++iteration )
	{
		rb_cells_build( &cells, particles->x, particles->y, count );
		deepest = rb_forces_max_overlap( &cells, particles, def->pool );
		if ( deepest <= def->tolerance )
		{
			break;
		}
		rbRelaxTask task = {
			.cells = &cells, .particles = particles, .reach = max_diameter, .shift_x = shift_x, .shift_y = shift_y
		};
		rb_tasks_parallel_for( def->pool, count, RB_INIT_MIN_RANGE, rb_init_relax_block, &task );
		for ( int i = 0; i < count; ++i )
		{
			particles->x[i] += shift_x[i];
			particles->y[i] += shift_y[i];
			rb_init_confine( def->radius, particles->diameter[i], particles->x + i, particles->y + i );
		}
	}
	bool allocated = shift_x != NULL && shift_y != NULL;
	free( shift_x );
	free( shift_y );
	rb_cells_destroy( &cells );
	if ( allocated == false )
	{
		rb_particles_destroy( particles );
		return rb_error_set( error, RB_ERR_RUNTIME, "init: error: out of memory for the relaxation" );
	}
	if ( deepest > def->tolerance )
	{
		rb_particles_destroy( particles );
		return rb_error_set( error, RB_ERR_INPUT,
							 "init: error: system.phi_init: overlaps remain after %d relaxation sweeps (got deepest "
							 "%.3g d at phi_init = %g, expected below %g d; lower phi_init)",
							 def->max_iterations, deepest, def->phi_init, def->tolerance );
	}
	// Again for the relaxed positions, which the run's loops and Box2D's arrays start from.
	status = rb_init_order( def->radius, particles, error );
	if ( status != RB_OK )
	{
		rb_particles_destroy( particles );
		return status;
	}
	report->iterations = iteration;
	report->max_overlap = deepest;
	report->phi = area / ( def->radius * def->radius );
	return RB_OK;
}
