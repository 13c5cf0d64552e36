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
	int* cell_start;  // side*side + 1 offsets into cell_particle, valid from cell low to high + 1
	int* cell_particle; // particle indices sorted by cell
	int* particle_cell; // cell of each particle in the list
	int low, high;		// the first and last cell a build touched; every cell outside them is empty
} rbCells;

// Covers [-extent, extent]^2; positions outside are clamped into the border cells.
rbStatus rb_cells_create( rbCells* cells, double extent, double cell_size, int capacity, rbError* error );
void rb_cells_destroy( rbCells* cells );

// Counting sort of particles 0 to count - 1 into their cells; cell_start is then valid for
// every cell.
void rb_cells_build( rbCells* cells, const double* x, const double* y, int count );

// Counting sort of the particles list[0 .. count) only, each cell's in list order. Only the cells
// from the first occupied one to the last are touched, so a list that fills a band of rows of a
// large grid costs that band; the grid outside it is empty to rb_cells_block.
void rb_cells_build_list( rbCells* cells, const double* x, const double* y, const int* list, int count );

// Positions outside the grid, and the grid's own edge, go to the border cells. A negative
// offset truncates to 0 as floor would after the clamp.
static inline int rb_cells_coordinate( const rbCells* cells, double position )
{
	double offset = ( position - cells->origin ) * cells->inverse_size;
	return offset < (double)cells->side ? ( offset > 0.0 ? (int)offset : 0 ) : cells->side - 1;
}

// The cell of a point, whether or not a particle of the list sits there.
static inline int rb_cells_at( const rbCells* cells, double x, double y )
{
	return rb_cells_coordinate( cells, y ) * cells->side + rb_cells_coordinate( cells, x );
}

// The slots [start, end) of cell_particle holding the cells first to last (inclusive) of a row:
// consecutive cells are consecutive in the sorted list. row, first and last lie in the grid.
static inline void rb_cells_row_span( const rbCells* cells, int row, int first, int last, int* start, int* end )
{
	// Offsets below the first touched cell are all 0 and above the last all the count: the
	// clamped index reads the same value as a build over the whole grid would have written.
	int low = cells->low, high = cells->high + 1;
	int begin = row * cells->side + first, finish = row * cells->side + last + 1;
	begin = begin < low ? low : ( begin > high ? high : begin );
	finish = finish < low ? low : ( finish > high ? high : finish );
	*start = cells->cell_start[begin];
	*end = cells->cell_start[finish];
}

// The 3 x 3 block of cells around a cell as at most three slot ranges [start, end) of
// cell_particle, one per row (rb_cells_row_span). Returns the number of rows (fewer at the
// border of the grid).
static inline int rb_cells_block( const rbCells* cells, int cell, int start[3], int end[3] )
{
	int side = cells->side;
	int cx = cell % side, cy = cell / side;
	int x_low = cx > 0 ? cx - 1 : 0, x_high = cx < side - 1 ? cx + 1 : side - 1;
	int rows = 0;
	for ( int row = cy > 0 ? cy - 1 : 0; row <= cy + 1 && row < side; ++row )
	{
		rb_cells_row_span( cells, row, x_low, x_high, start + rows, end + rows );
		rows += 1;
	}
	return rows;
}

// Writes into neighbours the indices j != i of the list whose centre lies within cutoff of
// particle i's (cutoff <= cell_size), i in the list or not; returns how many, at most capacity.
int rb_cells_gather( const rbCells* cells, const double* x, const double* y, int i, double cutoff, int* neighbours,
					 int capacity );
