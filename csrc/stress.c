// Per-disk virials: storage and the attraction's share (the contacts' is each engine's).
#include "stress.h"

#include <assert.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RB_STRESS_MIN_RANGE 512 // fewest disks per block of the attraction loop

rbStatus rb_virial_create( rbVirial* virial, int count, rbError* error )
{
	assert( count >= 0 );
	size_t size = (size_t)( count > 0 ? count : 1 ) * sizeof( double );
	virial->count = count;
	virial->xx = calloc( 1, size );
	virial->yy = calloc( 1, size );
	virial->xy = calloc( 1, size );
	if ( virial->xx == NULL || virial->yy == NULL || virial->xy == NULL )
	{
		rb_virial_destroy( virial );
		return rb_error_set( error, RB_ERR_RUNTIME, "stress: error: out of memory for the virials of %d disks", count );
	}
	return RB_OK;
}

void rb_virial_destroy( rbVirial* virial )
{
	free( virial->xx );
	free( virial->yy );
	free( virial->xy );
	memset( virial, 0, sizeof( *virial ) );
}

void rb_virial_clear( rbVirial* virial )
{
	size_t size = (size_t)virial->count * sizeof( double );
	memset( virial->xx, 0, size );
	memset( virial->yy, 0, size );
	memset( virial->xy, 0, size );
}

typedef struct rbStressTask
{
	const rbForceDef* def;
	const rbCells* cells;
	const rbParticles* particles;
	rbVirial* virial;
} rbStressTask;

// Disk i is pulled towards j by magnitude F along n = (x_j - x_i) / r: f_ij = F n and
// r_ij = -r n, so r_ij (x) f_ij = -F r n (x) n, half of it to i (j adds the other half).
static void rb_stress_attraction_block( int start, int end, uint32_t block, void* context )
{
	(void)block;
	const rbStressTask* task = context;
	const rbParticles* particles = task->particles;
	const double* x = particles->x;
	const double* y = particles->y;
	const double* diameter = particles->diameter;
	const rbCells* cells = task->cells;
	for ( int i = start; i < end; ++i )
	{
		double xx = 0.0, yy = 0.0, xy = 0.0;
		int first[3], last[3];
		int rows = rb_cells_block( cells, rb_cells_at( cells, x[i], y[i] ), first, last );
		for ( int row = 0; row < rows; ++row )
		{
			for ( int slot = first[row]; slot < last[row]; ++slot )
			{
				int j = cells->cell_particle[slot];
				double dx = x[j] - x[i], dy = y[j] - y[i];
				double r2 = dx * dx + dy * dy;
				if ( j == i || r2 == 0.0 )
				{
					continue;
				}
				double contact = 0.5 * ( diameter[i] + diameter[j] );
				double reach = contact + task->def->range;
				if ( r2 > reach * reach * ( 1.0 + 1e-9 ) )
				{
					continue;
				}
				double r = sqrt( r2 );
				double magnitude = rb_forces_attraction_at( task->def, r - contact );
				// -(1/2) F r n (x) n = -(1/2) (F / r) d (x) d, d = x_j - x_i
				double scale = -0.5 * magnitude / r;
				xx += scale * dx * dx;
				yy += scale * dy * dy;
				xy += scale * dx * dy;
			}
		}
		task->virial->xx[i] = xx;
		task->virial->yy[i] = yy;
		task->virial->xy[i] = xy;
	}
}

void rb_stress_attraction( const rbForceDef* def, const rbCells* cells, const rbParticles* particles,
						   rbVirial* virial, rbTaskPool* pool )
{
	assert( cells->cell_size >= rb_forces_cutoff( def, 0.0 ) );
	assert( virial->count == particles->count );
	rbStressTask task = { .def = def, .cells = cells, .particles = particles, .virial = virial };
	rb_tasks_parallel_for( pool, particles->count, RB_STRESS_MIN_RANGE, rb_stress_attraction_block, &task );
}
