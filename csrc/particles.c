// Allocation of the particle arrays.
#include "particles.h"

#include <stdlib.h>
#include <string.h>

rbStatus rb_particles_create( rbParticles* particles, int count, rbError* error )
{
	memset( particles, 0, sizeof( *particles ) );
	double** arrays[] = { &particles->x, &particles->y, &particles->vx, &particles->vy, &particles->diameter,
						  &particles->mass };
	for ( size_t i = 0; i < sizeof( arrays ) / sizeof( arrays[0] ); ++i )
	{
		*arrays[i] = calloc( (size_t)count, sizeof( double ) );
		if ( *arrays[i] == NULL )
		{
			rb_particles_destroy( particles );
			return rb_error_set( error, RB_ERR_RUNTIME, "particles: error: out of memory for %d particles", count );
		}
	}
	particles->count = count;
	return RB_OK;
}

void rb_particles_destroy( rbParticles* particles )
{
	free( particles->x );
	free( particles->y );
	free( particles->vx );
	free( particles->vy );
	free( particles->diameter );
	free( particles->mass );
	memset( particles, 0, sizeof( *particles ) );
}
