// A uniform cell list over the square around the domain: O(N) neighbour search.
#pragma once

#include "status.h"

// Cells of side at least the largest interaction distance, so neighbours lie in the 3 x 3 block.
typedef struct rbCells
{
	double cell_size; // [d]
	double origin;	  // lower-left corner of the grid, on both axes [d]
	int side;		  // cells per axis
	int capacity;	  // particles the arrays hold
	int* cell_start;  // side*side + 1 offsets into cell_particle
	int* cell_particle; // particle indices sorted by cell
	int* particle_cell; // cell of each particle
} rbCells;

// Covers [-extent, extent]^2; positions outside are clamped into the border cells.
rbStatus rb_cells_create( rbCells* cells, double extent, double cell_size, int capacity, rbError* error );
void rb_cells_destroy( rbCells* cells );

// Counting sort of the particles into their cells.
void rb_cells_build( rbCells* cells, const double* x, const double* y, int count );

// Writes into neighbours the indices j != i whose centre lies within cutoff of particle i's
// (cutoff <= cell_size); returns how many, at most capacity.
int rb_cells_gather( const rbCells* cells, const double* x, const double* y, int i, double cutoff, int* neighbours,
					 int capacity );
