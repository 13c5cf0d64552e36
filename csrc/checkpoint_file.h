// The /checkpoint group of a trajectory held open for writing: laid out, kept and read back by
// checkpoint.c for the writer (output.c), which calls it with every frame and on --resume.
// Shared by those two and by nothing else, so that HDF5 stays out of the public headers.
#pragma once

#include "checkpoint.h"
#include "particles.h"

#include <hdf5.h>

#define RB_SLOT_COUNT 2 // frame k's state in slot k % 2: the previous one survives a torn write

enum
{
	RB_STATE_POSITION,
	RB_STATE_VELOCITY,
	RB_STATE_ANGLE,
	RB_STATE_ANGULAR_VELOCITY,
	RB_STATE_FLAGS,
	RB_STATE_COUNT,
};

// The open group, its slots and their datasets (H5I_INVALID_HID while not open).
typedef struct rbCheckpointFile
{
	hid_t group;
	hid_t slots[RB_SLOT_COUNT];
	hid_t state[RB_SLOT_COUNT][RB_STATE_COUNT];
	double* pairs; // N x 2 float64 positions or velocities, on their way to or from a slot
	int particle_count;
} rbCheckpointFile;

// The /checkpoint group of a new file: counters, writer, stop_reason "running", empty slots.
int rb_checkpoint_layout( hid_t file, int particle_count );

// Every handle invalid and the buffer for particle_count particles; -1 out of memory (the
// handles are invalid then too, so rb_checkpoint_close may follow either way).
int rb_checkpoint_init( rbCheckpointFile* checkpoint, int particle_count );
// Opens the group of file, its slots and their datasets, by name (after the layout, on resume).
int rb_checkpoint_open( rbCheckpointFile* checkpoint, hid_t file );
// Closes whatever is open and frees the buffer.
void rb_checkpoint_close( rbCheckpointFile* checkpoint );

// Frame's full float64 state into slot frame % RB_SLOT_COUNT.
herr_t rb_checkpoint_write_state( rbCheckpointFile* checkpoint, long long frame, long long step, double time,
								  const rbParticles* particles );
// Counts the frames before frame_count as complete: only once they and their state are on disk.
herr_t rb_checkpoint_count_frames( rbCheckpointFile* checkpoint, long long frame_count );
herr_t rb_checkpoint_update_reason( rbCheckpointFile* checkpoint, const char* reason );
// Marks the run completed: the last write, so that a file saying so has everything before it.
herr_t rb_checkpoint_complete( rbCheckpointFile* checkpoint );

// The complete frames of the file at path (into checkpoint->frame_count): RB_ERR_INPUT when the
// counter is missing or there is no complete frame to resume from.
rbStatus rb_checkpoint_read_frames( rbCheckpointFile* checkpoint, const char* path, rbCheckpoint* where,
									rbError* error );
// The state of frame (its slot's positions, velocities, angles, flags) into state, and the
// frame's step and time into where; fails when the slot holds another frame.
herr_t rb_checkpoint_read_state( rbCheckpointFile* checkpoint, long long frame, rbParticles* state,
								 rbCheckpoint* where );
// RB_ERR_INPUT naming the first value of state (diameters and masses too) no engine can take.
rbStatus rb_checkpoint_check_state( const rbParticles* state, const char* path, long long frame, rbError* error );
// A resume takes the file over: one more resume, stop_reason "running", this process its writer.
herr_t rb_checkpoint_claim( rbCheckpointFile* checkpoint );
