// Initial state: GSL draws diameters and uniform positions in the disk; a Jacobi relaxation
// then pushes overlapping pairs apart until no overlap exceeds the tolerance.
#include "init.h"

#include "cells.h"
#include "forces.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include <assert.h>
#include <math.h>
#include <stdlib.h>

rbInitDef rb_init_default( void )
{
	rbInitDef def = {
		.radius = 400.0,
		.phi_init = 0.3,
		.polydispersity = 0.2,
		.mass = 1.0,
		.seed = 1,
		.tolerance = 1.0e-4,
		.max_iterations = 20000,
	};
	return def;
}

rbInitDef rb_init_make( const rbParams* params )
{
	rbInitDef def = rb_init_default();
	def.radius = params->radius;
	def.phi_init = params->phi_init;
	def.polydispersity = params->polydispersity;
	def.mass = params->mass;
	def.seed = (unsigned long)params->seed;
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

rbStatus rb_init_build( const rbInitDef* def, rbParticles* particles, rbInitReport* report, rbError* error )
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

	double mean_square = 0.0, area = 0.0, max_diameter = 0.0;
	for ( int i = 0; i < count; ++i )
	{
		mean_square += diameters[i] * diameters[i];
		area += 0.25 * diameters[i] * diameters[i];
		max_diameter = fmax( max_diameter, diameters[i] );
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
		deepest = rb_forces_max_overlap( &cells, particles );
		if ( deepest <= def->tolerance )
		{
			break;
		}
#pragma omp parallel for schedule( static )
		for ( int i = 0; i < count; ++i )
		{
			int neighbours[RB_NEIGHBOUR_CAPACITY];
			int found =
				rb_cells_gather( &cells, particles->x, particles->y, i, max_diameter, neighbours, RB_NEIGHBOUR_CAPACITY );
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
			shift_x[i] = sx;
			shift_y[i] = sy;
		}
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
	report->iterations = iteration;
	report->max_overlap = deepest;
	report->phi = area / ( def->radius * def->radius );
	return RB_OK;
}
