// Clean interruption: the handler stores the signal number and nothing else (async-signal-safe).
#include "signals.h"

#include <signal.h>
#include <stdio.h>
#include <string.h>

static volatile sig_atomic_t rb_signal_received = 0;

static void rb_signals_handle( int signal_number )
{
	if ( rb_signal_received == 0 )
	{
		rb_signal_received = signal_number;
	}
}

void rb_signals_install( void )
{
	struct sigaction action;
	memset( &action, 0, sizeof( action ) );
	action.sa_handler = rb_signals_handle;
	sigemptyset( &action.sa_mask );
	sigaddset( &action.sa_mask, SIGINT );
	sigaddset( &action.sa_mask, SIGTERM );
	// SA_RESETHAND: a second Ctrl-C (or SIGTERM) ends at once a run that is slow to finish its step.
	action.sa_flags = SA_RESETHAND | SA_RESTART;
	sigaction( SIGINT, &action, NULL );
	sigaction( SIGTERM, &action, NULL );
}

int rb_signals_received( void )
{
	return (int)rb_signal_received;
}

const char* rb_signals_name( int signal_number )
{
	static char name[32];
	switch ( signal_number )
	{
		case SIGINT:
			return "SIGINT";
		case SIGTERM:
			return "SIGTERM";
		default:
			snprintf( name, sizeof( name ), "signal %d", signal_number );
			return name;
	}
}
