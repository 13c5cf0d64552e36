// The contact engine interface: everything but contact resolution is shared, so an engine is
// create, step, read state and destroy. A new engine is one file and one line in engine.c.
// The registry depends on the parameters, never the reverse: params.c takes any engine name
// and rb_engine_check judges it.
#pragma once

#include "flow.h"
#include "params.h"
#include "particles.h"
#include "stress.h"
#include "tasks.h"

typedef struct rbEngine rbEngine; // each engine defines its own

typedef struct rbEngineDef
{
	const rbParams* params;
	const rbParticles* initial; // copied by create: positions, velocities, angles, flags
	double dt;					// the largest time step, chosen by choose_dt [tau]
	int thread_count;
	rbTaskPool* pool; // the run's threads (box2d needs one; reference: NULL runs on the caller)
} rbEngineDef;

typedef struct rbEngineClass
{
	const char* name;

	// Fills a one-line version of the library the engine uses, e.g. "Box2D 3.1.1".
	void ( *describe )( char* buffer, int capacity );

	// The largest time step: params->dt when positive (refused when unstable), else the engine's own.
	// A note on how it was chosen goes to note (may stay empty).
	rbStatus ( *choose_dt )( const rbParams* params, const rbParticles* initial, double* dt, char* note,
							 int note_capacity, rbError* error );

	rbStatus ( *create )( const rbEngineDef* def, rbEngine** engine, rbError* error );

	// Advances the state from t to t + dt, with 0 < dt <= the engine's largest time step, under
	// the fluid velocity and drag of flow (the run takes it at t + dt/2; rb_flow_at_rest before
	// the front starts).
	rbStatus ( *step )( rbEngine* engine, const rbFlowState* flow, double t, double dt, rbError* error );

	// Copies positions, velocities and, where the engine has them, angles, angular velocities
	// and flags into state (same count and order as the initial state).
	void ( *read_state )( rbEngine* engine, rbParticles* state );

	void ( *destroy )( rbEngine* engine );

	// Wall time spent so far in the contact library itself (Box2D's world step) [s], so a run can
	// report what the model's own forces cost beside it; NULL when contacts are not a separate call.
	double ( *contact_seconds )( const rbEngine* engine );
	// Where the rest of the steps' time went, the engine's own passes timed apart, as a phrase
	// ("attraction 1.2 s, ..."), so a run says which of them cost what; NULL when not timed.
	void ( *describe_own_seconds )( const rbEngine* engine, char* buffer, int capacity );

	// The virial W_i of each disk's contact forces, pairs and wall (stress.h), in the caller's
	// order into virial (overwritten), and the total normal force on the wall [k] into
	// *wall_force: box2d from the impulses of the last sub-step over its length (zero before the
	// first step), reference from its springs at the current state (run.stress).
	rbStatus ( *contact_virial )( rbEngine* engine, rbVirial* virial, double* wall_force, rbError* error );
} rbEngineClass;

// A monotonic wall clock [s].
double rb_engine_clock( void );

// NULL when no engine has this name.
const rbEngineClass* rb_engine_find( const char* name );

// "box2d|reference": the registered names, for messages.
const char* rb_engine_names( void );

// RB_ERR_INPUT unless name is registered; where ("run.ini:3", "--engine") begins the message.
rbStatus rb_engine_check( const char* name, const char* where, rbError* error );
