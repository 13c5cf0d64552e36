// The writer's open file, shared by the trajectory writer (output.c) and the checkpoint
// (checkpoint.c) and by nothing else.
#pragma once

#include "output.h"

#include <hdf5.h>

#include <sys/types.h>

#define RB_SERIES_COUNT 8 // position, velocity, the three observables; run.stress: two virials and the wall force
#define RB_SLOT_COUNT 2			// frame k's state in slot k % 2: the previous one survives a torn write
#define RB_REASON_CAPACITY 256	// fixed-length stop_reason: rewritten in place under SWMR

enum
{
	RB_STATE_POSITION,
	RB_STATE_VELOCITY,
	RB_STATE_ANGLE,
	RB_STATE_ANGULAR_VELOCITY,
	RB_STATE_FLAGS,
	RB_STATE_COUNT,
};

extern const char* const rb_state_names[RB_STATE_COUNT];

typedef struct rbSeries
{
	hid_t step;
	hid_t time;
	hid_t value;
	int rank; // of one frame of value: 0 (scalar) or 2 (N x 3)
	bool optional; // written only with run.stress: its handles stay invalid in a file without it
} rbSeries;

struct rbOutput
{
	hid_t file;
	int particle_count;
	long long frame_count;
	rbSeries series[RB_SERIES_COUNT];
	hid_t checkpoint;							  // the /checkpoint group
	hid_t slots[RB_SLOT_COUNT];					  // its slot groups
	hid_t state[RB_SLOT_COUNT][RB_STATE_COUNT]; // their datasets
	float* buffer;								  // N x 3 frame in float32
	double* pairs;								  // N x 2 float64 for the checkpoint
	char path[RB_PATH_CAPACITY];
	dev_t device; // of the file written, to tell at close whether path still names it
	ino_t inode;
};

enum
{
	RB_SERIES_POSITION,
	RB_SERIES_VELOCITY,
	RB_SERIES_FRONT,
	RB_SERIES_DRAG,
	RB_SERIES_OVERLAP,
	RB_SERIES_VIRIAL_CONTACT,	 // run.stress
	RB_SERIES_VIRIAL_ATTRACTION, // run.stress
	RB_SERIES_WALL_FORCE,		 // run.stress
};

// With every handle invalid and the buffers for particle_count particles; NULL out of memory.
rbOutput* rb_output_alloc( const char* path, int particle_count );
// Closes every handle that is open and frees output and its buffers.
void rb_output_free( rbOutput* output );
// Opens every dataset and group the frames write, by name (after create and on resume).
int rb_output_open_handles( rbOutput* output );
// Records which file the writer holds open: another process may rename a file over path.
int rb_output_identify( rbOutput* output );

// The /checkpoint group of a new file: counters, writer, stop_reason "running", empty slots.
int rb_checkpoint_layout( hid_t file, int particle_count );
// Frame's full float64 state into slot frame % RB_SLOT_COUNT.
herr_t rb_checkpoint_write_state( rbOutput* output, long long frame, long long step, double time,
								  const rbParticles* particles );
herr_t rb_checkpoint_update_reason( hid_t checkpoint, const char* reason );
