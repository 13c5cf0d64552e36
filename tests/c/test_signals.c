// Unit tests of the clean-interruption handlers: the first signal is recorded and the process
// goes on; a second one of the same kind would take the default action.
#include "signals.h"

#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

static void first_signal_is_recorded_and_the_process_goes_on( void** state )
{
	(void)state;
	rb_signals_install();
	assert_int_equal( rb_signals_received(), 0 );
	raise( SIGTERM );
	assert_int_equal( rb_signals_received(), SIGTERM );
	raise( SIGINT );
	assert_int_equal( rb_signals_received(), SIGTERM ); // the first one tells the exit code
	assert_string_equal( rb_signals_name( SIGTERM ), "SIGTERM" );
	assert_string_equal( rb_signals_name( SIGINT ), "SIGINT" );
	assert_string_equal( rb_signals_name( SIGHUP ), "signal 1" );
	// Each handler ran once and was reset: a second Ctrl-C or SIGTERM ends the process at once.
	struct sigaction action;
	sigaction( SIGTERM, NULL, &action );
	assert_ptr_equal( action.sa_handler, SIG_DFL );
	sigaction( SIGINT, NULL, &action );
	assert_ptr_equal( action.sa_handler, SIG_DFL );
}

int main( void )
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test( first_signal_is_recorded_and_the_process_goes_on ),
	};
	return cmocka_run_group_tests( tests, NULL, NULL );
}
