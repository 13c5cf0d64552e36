// The particle state shared by every engine: plain arrays, one entry per disk.
#pragma once

#include "status.h"

#include <stdint.h>

// Bits of rbParticles.flags: engine state beyond positions and velocities that a resumed run
// needs to continue as the interrupted one would have.
#define RB_PARTICLE_SWEPT 1	  // the front has passed this disk (box2d: it never sleeps again)
#define RB_PARTICLE_DISABLED 2 // box2d.disable_resting: out of Box2D, resting ahead of the front

typedef struct rbParticles
{
	int count;
	double* x;				  // centre [d]
	double* y;				  // centre [d]
	double* vx;				  // velocity [d / tau]
	double* vy;				  // velocity [d / tau]
	double* angle;			  // orientation [rad]; stays 0 for frictionless disks
	double* angular_velocity; // [rad / tau]
	double* diameter;		  // [d]
	double* mass;			  // [k tau^2 / d]
	uint8_t* flags;			  // RB_PARTICLE_* bits
} rbParticles;

// Every array zeroed.
rbStatus rb_particles_create( rbParticles* particles, int count, rbError* error );
void rb_particles_destroy( rbParticles* particles );
