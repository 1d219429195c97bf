// seedsim::log — where library code sends warnings and debug traces.
//
// Library code never prints: a message goes to the sink the program installed
// (apps/seedsim installs one writing "seedsim: warning: ..." to standard
// error), or nowhere when none is installed (the default: a library user sees
// nothing unless they ask). Callbacks given in a call's options (e.g. the
// pipeline's on_warning) take precedence where they exist; this sink is for
// messages with no such callback on their path.
//
// Thread-safety: every function may be called from any thread; the sink is
// called under a lock, one message at a time (so it need not be
// thread-safe itself, and lines never interleave). A forked worker keeps the
// sink of its parent.
#pragma once

#include <functional>
#include <string>

namespace seedsim::log {

enum class Level { kDebug = 0, kWarning = 1 };

// One message: its level and text (one line or a few, without a trailing newline).
using Sink = std::function<void(Level level, const std::string& message)>;

// Installs `sink` for the whole process (an empty function: messages are
// dropped). Messages below `min_level` are dropped without being formatted
// (see Enabled). Replaces any sink installed before.
void SetSink(Sink sink, Level min_level = Level::kWarning);

// True if a message of `level` would reach a sink: check it before building
// an expensive debug message.
bool Enabled(Level level);

// Sends `message` to the sink if Enabled(level).
void Write(Level level, const std::string& message);

inline void Warning(const std::string& message) { Write(Level::kWarning, message); }
inline void Debug(const std::string& message) { Write(Level::kDebug, message); }

}  // namespace seedsim::log
