// Cell list: a counting sort by cell index, rebuilt every step.
#include "cells.h"

#include <assert.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

rbStatus rb_cells_create( rbCells* cells, double extent, double cell_size, int capacity, rbError* error )
{
	assert( extent > 0.0 && cell_size > 0.0 && capacity >= 0 );
	memset( cells, 0, sizeof( *cells ) );
	cells->high = -1; // nothing touched yet
	cells->cell_size = cell_size;
	cells->inverse_size = 1.0 / cell_size;
	cells->side = (int)ceil( 2.0 * extent / cell_size );
	if ( cells->side < 1 )
	{
		cells->side = 1;
	}
	cells->origin = -0.5 * cell_size * cells->side;
	cells->capacity = capacity;
	size_t cell_count = (size_t)cells->side * (size_t)cells->side;
	cells->cell_start = calloc( cell_count + 1, sizeof( int ) );
	cells->cell_particle = malloc( ( capacity > 0 ? capacity : 1 ) * sizeof( int ) );
	cells->particle_cell = malloc( ( capacity > 0 ? capacity : 1 ) * sizeof( int ) );
	if ( cells->cell_start == NULL || cells->cell_particle == NULL || cells->particle_cell == NULL )
	{
		rb_cells_destroy( cells );
		return rb_error_set( error, RB_ERR_RUNTIME, "cells: error: out of memory for a %d x %d grid", cells->side,
							 cells->side );
	}
	return RB_OK;
}

void rb_cells_destroy( rbCells* cells )
{
	free( cells->cell_start );
	free( cells->cell_particle );
	free( cells->particle_cell );
	memset( cells, 0, sizeof( *cells ) );
}

// The sort itself; whole: cell_start over every cell, else over the occupied range only.
static void rb_cells_sort( rbCells* cells, const double* x, const double* y, const int* list, int count, bool whole )
{
	assert( count <= cells->capacity );
	int cell_count = cells->side * cells->side;
	int* start = cells->cell_start;
	int* particle_cell = cells->particle_cell;
	// Between builds cell_start is zero outside [low, high + 1]: clearing that range clears it all.
	memset( start + cells->low, 0, (size_t)( cells->high - cells->low + 2 ) * sizeof( int ) );
	int low = whole ? 0 : cell_count, high = whole ? cell_count - 1 : -1;
	for ( int k = 0; k < count; ++k )
	{
		int i = list != NULL ? list[k] : k;
		int cell = rb_cells_at( cells, x[i], y[i] );
		particle_cell[i] = cell;
		start[cell + 1] += 1;
		low = cell < low ? cell : low;
		high = cell > high ? cell : high;
	}
	if ( high < low )
	{
		low = 0;
		high = -1;
	}
	for ( int c = low; c <= high; ++c )
	{
		start[c + 1] += start[c];
	}
	// Filling each cell from its end keeps the sort stable with one cursor array: start itself.
	int* cell_particle = cells->cell_particle;
	for ( int k = count - 1; k >= 0; --k )
	{
		int i = list != NULL ? list[k] : k;
		int slot = --start[particle_cell[i] + 1];
		cell_particle[slot] = i;
	}
	// After the loop start[c + 1] holds the first slot of cell c; shift back to offsets.
	memmove( start + low, start + low + 1, (size_t)( high - low + 1 ) * sizeof( int ) );
	start[high + 1] = count;
	cells->low = low;
	cells->high = high;
}

void rb_cells_build( rbCells* cells, const double* x, const double* y, int count )
{
	rb_cells_sort( cells, x, y, NULL, count, true );
}

void rb_cells_build_list( rbCells* cells, const double* x, const double* y, const int* list, int count )
{
	rb_cells_sort( cells, x, y, list, count, false );
}

int rb_cells_gather( const rbCells* cells, const double* x, const double* y, int i, double cutoff, int* neighbours,
					 int capacity )
{
	assert( cutoff <= cells->cell_size * ( 1.0 + 1e-12 ) );
	double xi = x[i], yi = y[i];
	double cutoff2 = cutoff * cutoff;
	int start[3], end[3];
	int rows = rb_cells_block( cells, rb_cells_at( cells, xi, yi ), start, end );
	int found = 0;
	for ( int r = 0; r < rows; ++r )
	{
		for ( int slot = start[r]; slot < end[r]; ++slot )
		{
			int j = cells->cell_particle[slot];
			double dx = x[j] - xi, dy = y[j] - yi;
			if ( dx * dx + dy * dy < cutoff2 && j != i )
			{
				// Disks of diameter >= 0.5 d cannot crowd more than a few dozen centres into the cutoff.
				assert( found < capacity );
				neighbours[found++] = j;
			}
		}
	}
	return found;
}
