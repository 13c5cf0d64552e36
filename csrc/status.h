// Status codes and the one-line error message every fallible function fills.
#pragma once

// Exit codes of raftbox are these values, but for RB_INTERRUPTED.
typedef enum rbStatus
{
	RB_OK = 0,
	RB_ERR_RUNTIME = 1, // the run failed: I/O error, instability, escaped particle
	RB_ERR_INPUT = 2,	// the user's input is invalid: nothing was run or written
	RB_INTERRUPTED = 3, // SIGINT or SIGTERM stopped the run cleanly: raftbox exits with 128 + the signal
} rbStatus;

// Messages follow "WHERE: error: KEY: WHY (got X, expected Y)".
typedef struct rbError
{
	char message[1024];
} rbError;

// Fills error->message (printf format) and returns status, so callers can write
// `return rb_error_set( error, RB_ERR_INPUT, "..." );`.
rbStatus rb_error_set( rbError* error, rbStatus status, const char* format, ... ) __attribute__( ( format( printf, 3, 4 ) ) );
