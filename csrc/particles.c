// Allocation of the particle arrays.
#include "particles.h"

#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

rbStatus rb_particles_create( rbParticles* particles, int count, rbError* error )
{
	memset( particles, 0, sizeof( *particles ) );
	double** arrays[] = { &particles->x,	 &particles->y,				   &particles->vx,		 &particles->vy,
						  &particles->angle, &particles->angular_velocity, &particles->diameter, &particles->mass };
	size_t size = count > 0 ? (size_t)count : 1;
	bool failed = false;
	for ( size_t i = 0; i < sizeof( arrays ) / sizeof( arrays[0] ); ++i )
	{
		*arrays[i] = calloc( size, sizeof( double ) );
		failed |= *arrays[i] == NULL;
	}
	particles->flags = calloc( size, 1 );
	if ( failed || particles->flags == NULL )
	{
		rb_particles_destroy( particles );
		return rb_error_set( error, RB_ERR_RUNTIME, "particles: error: out of memory for %d particles", count );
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
	free( particles->angle );
	free( particles->angular_velocity );
	free( particles->diameter );
	free( particles->mass );
	free( particles->flags );
	memset( particles, 0, sizeof( *particles ) );
}
