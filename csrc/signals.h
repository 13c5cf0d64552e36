// SIGINT and SIGTERM end a run cleanly: the handler only records the signal; the run loop
// stops between steps, closes the trajectory and raftbox exits with 128 + the signal number.
#pragma once

// Installs the handlers for SIGINT and SIGTERM. A second signal of the same kind takes the
// default action (the process ends at once; the trajectory stays readable, see output.h).
void rb_signals_install( void );

// The first signal received since rb_signals_install, 0 when none.
int rb_signals_received( void );

// "SIGINT", "SIGTERM" or "signal N".
const char* rb_signals_name( int signal_number );
