"""Settings every pytest run of the project shares."""
import signal


def pytest_configure(config):
    """Ctrl-C reachable in the tests, however make was started.

    A shell that starts a command in the background without job control
    (``make test &`` in a script) starts it with SIGINT ignored, and Python
    then leaves SIGINT ignored: Ctrl-C could never reach such a process, so
    needsbot's interrupt handling (finish the runs done, keep them, exit
    130) never runs and the tests that send SIGINT, to pytest itself or to
    a command they start, fail only there.  Python's own handler here is
    inherited as the default action by every command the tests start (exec
    keeps an ignored signal ignored, a handled one becomes SIG_DFL)."""
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
