// The model's non-contact forces: pair attraction and the implicit drag against the fluid.
#pragma once

#include "cells.h"
#include "flow.h"
#include "particles.h"
#include "tasks.h"

#include <stdint.h>

#define RB_NEIGHBOUR_CAPACITY 64

// The attraction law against the surface gap g, for g < range r_c (contact g <= 0 included):
//   constant  F(g) = A                                  (the paper's model)
//   harmonic  F(g) = 2 A (1 - max(g, 0) / r_c)          (from U(g) = -A r_c (1 - g/r_c)^2)
// Both do the same work to pull a touching pair out of range, the depth of the pair's well:
//   constant  W = integral_0^r_c A dg = A r_c
//   harmonic  W = integral_0^r_c 2 A (1 - g/r_c) dg = 2 A (r_c - r_c/2) = A r_c
// so they differ only in the shape of the well. The harmonic force is linear in the gap and
// vanishes continuously at r_c; at contact it is the largest, 2 A, and stays 2 A at overlap
// (g < 0), where the contact force takes over.
typedef enum rbAttractionLaw
{
	RB_ATTRACTION_CONSTANT,
	RB_ATTRACTION_HARMONIC,
} rbAttractionLaw;

typedef struct rbForceDef
{
	double attraction;	 // scale A of the pair attraction [k]
	double range;		 // the attraction acts for surface gaps g < range, contact (g <= 0) included [d]
	rbAttractionLaw law; // its shape against g (above)
} rbForceDef;

rbForceDef rb_forces_default( void );
rbForceDef rb_forces_make( const rbParams* params );

// The largest centre distance at which a pair can interact: d_max + range [d].
double rb_forces_cutoff( const rbForceDef* def, double max_diameter );

// Magnitude of the attraction at surface gap g (the laws above) [k].
static inline double rb_forces_attraction_at( const rbForceDef* def, double gap )
{
	if ( gap >= def->range )
	{
		return 0.0;
	}
	if ( def->law == RB_ATTRACTION_CONSTANT )
	{
		return def->attraction;
	}
	return gap <= 0.0 ? 2.0 * def->attraction : 2.0 * def->attraction * ( 1.0 - gap / def->range );
}

// The neighbours an attraction pass finds attracting a listed particle, each recorded once:
// flag[j] set and j appended to list, unless skip[j] is set (the box2d engine skips its awake
// disks: only a sleeper or a disk out of Box2D is woken by being in range, so only those need
// finding, and a list of them spares a pass over every disk). list holds them in no fixed order
// (threads append as they find); the caller clears the flags it listed.
typedef struct rbInRange
{
	const uint8_t* skip; // neighbours not to record (NULL: none)
	uint8_t* flag;		 // zero but for the disks recorded (by this pass or an earlier one)
	int* list;			 // room for every particle
	int count;
} rbInRange;

// Sums, for each particle i in list, the attraction from every neighbour in range into
// (fx[i], fy[i]) (overwritten): the neighbours in cells, then, when fixed_cells is not NULL,
// those in fixed_cells with fixed_member[j] set (the box2d engine keeps its disks out of Box2D
// there, sorted only when that set changes; an entry that has left it is not a member). When
// in_range is not NULL, every neighbour j that attracts a listed particle is recorded there
// (above). Deterministic for any thread count: each particle sums its own pairs in cell order.
// pool NULL: on the calling thread.
void rb_forces_attraction( const rbForceDef* def, const rbCells* cells, const rbCells* fixed_cells,
						   const uint8_t* fixed_member, const rbParticles* particles, const int* list, int list_count,
						   double* fx, double* fy, rbInRange* in_range, rbTaskPool* pool );

// Backward-Euler step of m dv/dt = f - c (v - u) over h: the drag is implicit, so the update
// is stable for any c h / m and relaxes v exactly onto the terminal velocity u + f / c.
//   v' = (v + h (f + c u) / m) / (1 + h c / m)
static inline double rb_forces_drag_update( double v, double f, double u, double c, double m, double h )
{
	return ( v + h * ( f + c * u ) / m ) / ( 1.0 + h * c / m );
}

// The deepest overlap max((d_i + d_j)/2 - |x_i - x_j|, 0) over all pairs [d]. Cells must be built.
double rb_forces_max_overlap( const rbCells* cells, const rbParticles* particles, rbTaskPool* pool );
