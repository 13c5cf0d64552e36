// A uniform cell list over the square around the domain: O(N) neighbour search.
#pragma once

#include "status.h"

// Cells of side at least the largest interaction distance, so neighbours lie in the 3 x 3 block.
typedef struct rbCells
{
	double cell_size; // [d]
	double inverse_size; // 1 / cell_size [1/d]: the build multiplies instead of dividing
	double origin;	  // lower-left corner of the grid, on both axes [d]
	int side;		  // cells per axis
	int capacity;	  // particles the arrays hold
	int* cell_start;  // side*side + 1 offsets into cell_particle
	int* cell_particle; // particle indices sorted by cell
	int* particle_cell; // cell of each particle
	// Positions in cell_particle's order: the neighbour loops read a row of the 3 x 3 block
	// contiguously instead of gathering x[j], y[j] through the index.
	double* slot_x; // [d]
	double* slot_y; // [d]
} rbCells;

// Covers [-extent, extent]^2; positions outside are clamped into the border cells.
rbStatus rb_cells_create( rbCells* cells, double extent, double cell_size, int capacity, rbError* error );
void rb_cells_destroy( rbCells* cells );

// Counting sort of the particles into their cells.
void rb_cells_build( rbCells* cells, const double* x, const double* y, int count );

// The 3 x 3 block of cells around a cell as at most three slot ranges [start, end) of
// cell_particle, one per row: the three cells of a row are consecutive in the sorted list.
// Returns the number of rows (fewer at the border of the grid).
static inline int rb_cells_block( const rbCells* cells, int cell, int start[3], int end[3] )
{
	int side = cells->side;
	int cx = cell % side, cy = cell / side;
	int x_low = cx > 0 ? cx - 1 : 0, x_high = cx < side - 1 ? cx + 1 : side - 1;
	int rows = 0;
	for ( int row = cy > 0 ? cy - 1 : 0; row <= cy + 1 && row < side; ++row )
	{
		start[rows] = cells->cell_start[row * side + x_low];
		end[rows] = cells->cell_start[row * side + x_high + 1];
		rows += 1;
	}
	return rows;
}

// Writes into neighbours the indices j != i whose centre lies within cutoff of particle i's
// (cutoff <= cell_size); returns how many, at most capacity. x and y are the positions the
// list was built from.
int rb_cells_gather( const rbCells* cells, const double* x, const double* y, int i, double cutoff, int* neighbours,
					 int capacity );
