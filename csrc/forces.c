// Pair attraction over the cell list, the drag update and the overlap diagnostic.
#include "forces.h"

#include <assert.h>
#include <math.h>
#include <string.h>

// The defaults are the parameters' (params.c), the one place they are written.
rbForceDef rb_forces_default( void )
{
	rbParams params = rb_params_default();
	return rb_forces_make( &params );
}

rbForceDef rb_forces_make( const rbParams* params )
{
	rbForceDef def = {
		.attraction = params->attraction,
		.range = params->attraction_range,
		.law = strcmp( params->attraction_law, "harmonic" ) == 0 ? RB_ATTRACTION_HARMONIC : RB_ATTRACTION_CONSTANT,
	};
	return def;
}

double rb_forces_cutoff( const rbForceDef* def, double max_diameter )
{
	return max_diameter + def->range;
}

// Fewest particles per block of a parallel loop: below this a block costs more than it saves.
#define RB_FORCES_MIN_RANGE 512

typedef struct rbAttractionTask
{
	const rbForceDef* def;
	const rbCells* cells;
	const rbCells* fixed_cells;
	const uint8_t* fixed_member;
	const rbParticles* particles;
	const int* list;
	double* fx;
	double* fy;
	rbInRange* in_range;
} rbAttractionTask;

// Records neighbour j in in_range once, whichever block finds it first.
static inline void rb_forces_record( rbInRange* in_range, int j )
{
	if ( ( in_range->skip != NULL && in_range->skip[j] ) || __atomic_load_n( in_range->flag + j, __ATOMIC_RELAXED ) )
	{
		return;
	}
	if ( __atomic_exchange_n( in_range->flag + j, (uint8_t)1, __ATOMIC_RELAXED ) == 0 )
	{
		int slot = __atomic_fetch_add( &in_range->count, 1, __ATOMIC_RELAXED );
		in_range->list[slot] = j;
	}
}

// Adds to (sum_x, sum_y) the attraction on particle i from the entries of one cell list near it
// with member[j] set (member NULL: every entry), recording them in in_range.
static inline void rb_forces_attraction_sum( const rbForceDef* def, const rbCells* cells, const uint8_t* member,
											 const rbParticles* particles, int i, double* sum_x, double* sum_y,
											 rbInRange* in_range )
{
	const double* restrict x = particles->x;
	const double* restrict y = particles->y;
	const double* restrict diameter = particles->diameter;
	const int* restrict cell_particle = cells->cell_particle;
	double xi = x[i], yi = y[i];
	double range = def->range;
	// Most candidates lie beyond every pair's reach, which the cell side bounds: that test needs
	// no diameter.
	double farthest2 = cells->cell_size * cells->cell_size * ( 1.0 + 1e-9 );
	int start[3], end[3];
	int rows = rb_cells_block( cells, rb_cells_at( cells, xi, yi ), start, end );
	for ( int row = 0; row < rows; ++row )
	{
		for ( int slot = start[row]; slot < end[row]; ++slot )
		{
			int j = cell_particle[slot];
			double dx = x[j] - xi, dy = y[j] - yi;
			double r2 = dx * dx + dy * dy;
			if ( r2 > farthest2 || r2 == 0.0 )
			{
				continue;
			}
			double contact = 0.5 * ( diameter[i] + diameter[j] );
			double reach = contact + range;
			// The rest skip their square root too when out of this pair's reach; the margin
			// leaves the decision to the exact gap test.
			if ( r2 > reach * reach * ( 1.0 + 1e-9 ) || j == i || ( member != NULL && member[j] == 0 ) )
			{
				continue;
			}
			double distance = sqrt( r2 );
			double magnitude = rb_forces_attraction_at( def, distance - contact );
			if ( magnitude == 0.0 )
			{
				continue;
			}
			*sum_x += magnitude * dx / distance;
			*sum_y += magnitude * dy / distance;
			if ( in_range != NULL )
			{
				rb_forces_record( in_range, j );
			}
		}
	}
}

static void rb_forces_attraction_block( int start_item, int end_item, uint32_t block, void* context )
{
	(void)block;
	const rbAttractionTask* task = context;
	for ( int k = start_item; k < end_item; ++k )
	{
		int i = task->list[k];
		double sum_x = 0.0, sum_y = 0.0;
		rb_forces_attraction_sum( task->def, task->cells, NULL, task->particles, i, &sum_x, &sum_y, task->in_range );
		if ( task->fixed_cells != NULL )
		{
			rb_forces_attraction_sum( task->def, task->fixed_cells, task->fixed_member, task->particles, i, &sum_x,
									  &sum_y, task->in_range );
		}
		task->fx[i] = sum_x;
		task->fy[i] = sum_y;
	}
}

void rb_forces_attraction( const rbForceDef* def, const rbCells* cells, const rbCells* fixed_cells,
						   const uint8_t* fixed_member, const rbParticles* particles, const int* list, int list_count,
						   double* fx, double* fy, rbInRange* in_range, rbTaskPool* pool )
{
	assert( cells->cell_size >= rb_forces_cutoff( def, 0.0 ) );
	assert( fixed_cells == NULL || ( fixed_cells->cell_size == cells->cell_size && fixed_member != NULL ) );
	rbAttractionTask task = { .def = def,
							  .cells = cells,
							  .fixed_cells = fixed_cells,
							  .fixed_member = fixed_member,
							  .particles = particles,
							  .list = list,
							  .fx = fx,
							  .fy = fy,
							  .in_range = in_range };
	rb_tasks_parallel_for( pool, list_count, RB_FORCES_MIN_RANGE, rb_forces_attraction_block, &task );
}

typedef struct rbOverlapTask
{
	const rbCells* cells;
	const rbParticles* particles;
	double deepest[RB_TASKS_WORKERS]; // per block
} rbOverlapTask;

static void rb_forces_overlap_block( int start, int end, uint32_t block, void* context )
{
	rbOverlapTask* task = context;
	const rbParticles* particles = task->particles;
	double deepest = 0.0;
	for ( int i = start; i < end; ++i )
	{
		int neighbours[RB_NEIGHBOUR_CAPACITY];
		int count = rb_cells_gather( task->cells, particles->x, particles->y, i, task->cells->cell_size, neighbours,
									 RB_NEIGHBOUR_CAPACITY );
		for ( int n = 0; n < count; ++n )
		{
			int j = neighbours[n];
			double dx = particles->x[j] - particles->x[i], dy = particles->y[j] - particles->y[i];
			double overlap = 0.5 * ( particles->diameter[i] + particles->diameter[j] ) - sqrt( dx * dx + dy * dy );
			deepest = overlap > deepest ? overlap : deepest;
		}
	}
	task->deepest[block] = deepest;
}

double rb_forces_max_overlap( const rbCells* cells, const rbParticles* particles, rbTaskPool* pool )
{
	rbOverlapTask task = { .cells = cells, .particles = particles };
	rb_tasks_parallel_for( pool, particles->count, RB_FORCES_MIN_RANGE, rb_forces_overlap_block, &task );
	double deepest = 0.0;
	for ( int b = 0; b < RB_TASKS_WORKERS; ++b )
	{
		deepest = task.deepest[b] > deepest ? task.deepest[b] : deepest;
	}
	return deepest;
}
