// The particle state shared by every engine: plain arrays, one entry per disk.
#pragma once

#include "status.h"

typedef struct rbParticles
{
	int count;
	double* x;		  // centre [d]
	double* y;		  // centre [d]
	double* vx;		  // velocity [d / tau]
	double* vy;		  // velocity [d / tau]
	double* diameter; // [d]
	double* mass;	  // [k tau^2 / d]
} rbParticles;

rbStatus rb_particles_create( rbParticles* particles, int count, rbError* error );
void rb_particles_destroy( rbParticles* particles );
