// Run configuration: every INI key with its default, unit, allowed range and help text.
#pragma once

#include "status.h"

#include <stdbool.h>
#include <stdio.h>

#define RB_NAME_CAPACITY 32
#define RB_PATH_CAPACITY 4096
#define RB_PARAM_CAPACITY 40 // keys in the table, at most

// Every physical field is in the natural units of docs/model.md: length d (mean diameter),
// force k (attraction strength), time tau = (mu rho d^6 / k^2)^(1/3), mass k tau^2 / d.
typedef struct rbParams
{
	// [system]
	double radius;		   // R_sys, radius of the confining wall [d]
	double phi_init;	   // initial areal packing fraction [-]
	double polydispersity; // diameters uniform in [1 - p, 1 + p] [d]
	long long seed;		   // GSL random seed of the initial placement [-]
	double mass;		   // mean particle mass; each mass scales with its disk area [k tau^2 / d]
	double relax_time;	   // time the raft relaxes with the attraction on before the front starts [tau]

	// [forces]
	double attraction;		 // magnitude of the short-range attraction [k]
	double attraction_range; // attraction acts for surface gaps below this [d]
	double friction;		 // Coulomb friction coefficient between disks (box2d engine) [-]
	char attraction_law[RB_NAME_CAPACITY]; // constant | harmonic force against the gap (forces.h)

	// [surfactant]
	double dgamma;	// surface-tension contrast [k / d]
	double K;		// prefactor of the front law R_s = K (dgamma^2 / (mu rho))^(1/4) t^(3/4) [-]
	double phi_rcp; // random close packing fraction in 2D, enters the drag coefficient [-]
	char drag_region[RB_NAME_CAPACITY]; // everywhere | front: where the drag acts (flow.h)

	// [run]
	char engine[RB_NAME_CAPACITY];		 // contact engine, a name registered in engine.c
	double dt;							 // largest time step, 0 = the engine's default [tau]
	double front_step;					 // largest front advance per step, 0 = off [d]
	double substep;						 // longest Box2D sub-step [tau]
	double stop_time;					 // stop at this time, 0 = no time limit [tau]
	double stop_front_fraction;			 // stop when R_s reaches this fraction of R_sys, 0 = off [-]
	int frames;							 // number of frames written, first and last included [-]
	char frame_spacing[RB_NAME_CAPACITY]; // log | linear spacing of frames in time
	char output[RB_PATH_CAPACITY];		 // trajectory file (H5MD); -o overrides it
	bool compress;						 // deflate the frames' positions and velocities [-]
	bool stress;						 // write each disk's contact and attraction virial per frame [-]

	// [box2d]
	bool sleep;			   // let Box2D put resting islands to sleep [-]
	double sleep_velocity; // speed below which a body may sleep [d / tau]
	bool disable_resting;  // take sleeping far-field clusters out of Box2D until disturbed [-]

	// [reference]
	double stiffness; // normal spring constant of a contact [k / d]
	double damping;	  // normal damping rate of a contact, per unit reduced mass [1 / tau]

	// [eos] the equation-of-state run: a shrinking wall instead of the surfactant (docs/mechanics.md)
	double wall_speed; // speed of the wall's inward motion, 0 = off (the surfactant run) [d / tau]
	double eos_drag;   // drag coefficient on every disk, the fluid at rest [k tau / d]
	double phi_end;	   // the run ends when the disks' area fills this fraction of the wall's disk [-]

	// [units] (optional physical values; 0 = not given)
	double unit_d;		// mean particle diameter [m]
	double unit_dgamma; // surface-tension contrast [N / m]
	double unit_mu;		// dynamic viscosity of the water [Pa s]
	double unit_rho;	// density of the water [kg / m^3]

	// Where each value came from, so that errors found later name the file, line and key.
	char source[RB_PATH_CAPACITY]; // the INI file (or the trajectory whose config was read)
	int lines[RB_PARAM_CAPACITY];  // line of each key (table order) in source; 0 default, -1 an option
	const char* options[RB_PARAM_CAPACITY]; // the option that set each key of line -1: "--set", "-o", ...
} rbParams;

// Physical scales derived from [units], when given.
typedef struct rbUnits
{
	bool defined;
	double length_m;		 // d in metres
	double force_N;			 // k in newtons
	double time_s;			 // tau in seconds
	double mass_kg;			 // k tau^2 / d in kilograms
	double velocity_m_per_s; // d / tau in metres per second
} rbUnits;

typedef enum rbValueType
{
	RB_TYPE_DOUBLE,
	RB_TYPE_INT,
	RB_TYPE_SEED,
	RB_TYPE_BOOL,
	RB_TYPE_CHOICE,
	RB_TYPE_ENGINE, // a name, checked against the registry by rb_engine_check (engine.h)
	RB_TYPE_PATH,
} rbValueType;

// One INI key: where it lives in rbParams and what it accepts.
typedef struct rbParamInfo
{
	const char* section;
	const char* key;
	rbValueType type;
	size_t offset;
	double min, max;	 // allowed closed range for numbers
	bool min_exclusive;	 // the range is open at min
	const char* choices; // "a|b" for RB_TYPE_CHOICE
	const char* unit;
	const char* help;
} rbParamInfo;

rbParams rb_params_default( void );

// The table of every key, in file order; count in *count.
const rbParamInfo* rb_params_table( int* count );

// Reads an INI file over params. Unknown sections or keys, duplicates and values of the
// wrong type or out of range are errors naming file, line and key; so are an unreadable file
// and lines longer than inih's INI_MAX_LINE.
rbStatus rb_params_load( rbParams* params, const char* path, rbError* error );

// The same from an open stream; name stands for the file in messages and in params->source.
rbStatus rb_params_load_stream( rbParams* params, FILE* stream, const char* name, rbError* error );

// Applies "section.key=value" (the --set option).
rbStatus rb_params_set( rbParams* params, const char* assignment, rbError* error );

// Sets a key that exists to value on behalf of a command-line option (e.g. "-o", a string that
// outlives params), which messages name as the place of the error and of the key's later errors.
rbStatus rb_params_override( rbParams* params, const char* section, const char* key, const char* value,
							 const char* option, rbError* error );

// Checks the relations between keys that no single range expresses.
rbStatus rb_params_validate( const rbParams* params, rbError* error );

// Where the value of key ("section.key") came from: "run.ini:3", "run.ini" for a default,
// the option ("--set", "-o", "--engine") for an override.
void rb_params_where( const rbParams* params, const char* key, char* buffer, int capacity );

// Moves an input error found after loading (by init, an engine or the run schedule) onto the
// key that caused it: "ANYWHERE: error: REST" becomes "WHERE(key): error: REST".
void rb_params_blame( const rbParams* params, const char* key, rbError* error );

// Writes a complete INI with every key and its value; with engine_names ("box2d|reference",
// rb_engine_names) also each key's unit, help and range as comments, NULL: values only.
void rb_params_write_ini( const rbParams* params, FILE* file, const char* engine_names );

// Formats one value as it would appear in an INI file.
void rb_params_format_value( const rbParams* params, const rbParamInfo* info, char* buffer, int capacity );

rbUnits rb_params_units( const rbParams* params );
