#pragma once
// SIGINT/SIGTERM handling: the first signal asks every loop to stop (they poll stop_requested() at
// least every 100 ms, so shutdown takes well under a second); a second one exits at once.

namespace ocellus {

void install_stop_signals();
bool stop_requested();
void request_stop(); // the same as a first signal, for tests and internal failures
void clear_stop_request(); // for tests that run several pipelines in one process

} // namespace ocellus
