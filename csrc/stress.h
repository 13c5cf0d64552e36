// The contact stress of every disk: its virial W_i from its pair forces (run.stress).
//
// Convention (docs/output-format.md#stress). For disk i with centre x_i and the force f_ij that
// disk j exerts on it, r_ij = x_i - x_j, the virial of disk i is the half-sum
//   W_i = (1/2) sum_j r_ij (x) f_ij                                           [k d]
// so that each pair's r_ij (x) f_ij is shared equally by its two disks and sum_i W_i is the
// total pair virial sum_pairs r_ij (x) f_ij. A contact against the wall, which is no disk, adds
// its whole -b (x) f, b = (R_sys - |x_i|) e_r the branch from the centre to the wall and f the
// wall's force on the disk. For central forces W_i is symmetric; with friction (box2d) only its
// symmetric part is kept. A repulsive contact gives tr W > 0, the attraction tr W < 0.
// The stress tensor is sigma_i = -W_i / A_i (tension positive) and the pressure
// p_i = tr W_i / (2 A_i), A_i the disk's own area of the plane (raftan divides by the Voronoi
// cell, raftan.stress). raftbox writes W_i, not sigma_i: the Voronoi cell needs a tessellation,
// which the analysis already does, and W_i sums exactly where a cell area does not.
//
// Static equilibrium (sum_j f_ij + F_i = 0 for an external force F_i on each disk) gives the
// virial theorem sum_i W_i = -sum_i x_i (x) F_i, which the tests use as ground truth.
#pragma once

#include "cells.h"
#include "forces.h"
#include "particles.h"
#include "status.h"
#include "tasks.h"

// One symmetric 2 x 2 tensor per disk, as a struct of arrays [k d].
typedef struct rbVirial
{
	int count;
	double* xx;
	double* yy;
	double* xy;
} rbVirial;

// Arrays for count disks, zeroed.
rbStatus rb_virial_create( rbVirial* virial, int count, rbError* error );
void rb_virial_destroy( rbVirial* virial );
void rb_virial_clear( rbVirial* virial );

// Adds to disk i the symmetric part of scale r (x) f.
static inline void rb_virial_add( rbVirial* virial, int i, double scale, double rx, double ry, double fx, double fy )
{
	virial->xx[i] += scale * rx * fx;
	virial->yy[i] += scale * ry * fy;
	virial->xy[i] += scale * 0.5 * ( rx * fy + ry * fx );
}

// The attraction's W_i of every disk at the particles' positions into virial (overwritten).
// cells must be built on these positions with a side of at least rb_forces_cutoff.
// Deterministic for any thread count (each disk sums its own pairs); pool NULL: the caller's thread.
void rb_stress_attraction( const rbForceDef* def, const rbCells* cells, const rbParticles* particles,
						   rbVirial* virial, rbTaskPool* pool );
