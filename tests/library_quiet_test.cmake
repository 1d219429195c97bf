cmake_minimum_required(VERSION 3.20)
# The library never prints and never touches process state (issue 27, item 4):
# every non-test source under libsim/ is searched for printing to the standard
# streams, environment reads and writes, signal handling and locale changes.
# Each rule has an allow-list of files, with the reason. Usage:
#   cmake -DSOURCE_DIR=<repo> -P tests/library_quiet_test.cmake
# A second mode proves the rules catch what they should:
#   cmake -DSOURCE_DIR=<repo> -DPLANT=1 -P tests/library_quiet_test.cmake
# checks a planted file of offences and fails unless every rule fires.

# rule name; regex; allowed files (relative to libsim/), ";"-separated.
set(rules
  "print to stdout/stderr"
  "(^|[^a-z_])(printf|puts|putchar|perror)[ \t]*\\(|std::(cout|cerr|clog)|(fprintf|fputs|fputc|putc|fwrite|vfprintf)[ \t]*\\(.*(stdout|stderr)|::write[ \t]*\\([ \t]*[12][ \t]*,"
  # dem/reduced_validation.h: a header for the dem tests only (never installed), printing their figures.
  "dem/reduced_validation.h"

  "environment"
  "(getenv|secure_getenv|setenv|unsetenv|putenv|clearenv)[ \t]*\\(|[^a-z_]environ[^a-z_]"
  # base/user_env.cc: the one place documented user settings are read (base/user_env.h).
  "base/user_env.cc"

  "signal handling"
  "(^|[^a-z_])(signal|sigaction|sigprocmask|pthread_sigmask|sigaltstack|raise)\\("
  # spice/engine.cc: crash containment of ngspice (engine.h, "Crash containment"): SIGSEGV/SIGBUS/SIGFPE
  # handlers chained to whatever was installed before, an alternate stack per calling thread.
  "spice/engine.cc"

  "locale"
  "(setlocale|uselocale|std::locale::global)[ \t]*\\("
  # spice/engine.cc: the "C" numeric locale for the calling thread only (uselocale), around ngspice calls.
  "spice/engine.cc")

if(PLANT)
  # A private temporary folder (mktemp -d), removed at the end.
  set(tmp "$ENV{TMPDIR}")
  if(NOT tmp)
    set(tmp "/tmp")
  endif()
  execute_process(COMMAND mktemp -d "${tmp}/seedsim-library-quiet.XXXXXX" OUTPUT_VARIABLE plant_dir
                  OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "mktemp -d failed")
  endif()
  file(MAKE_DIRECTORY "${plant_dir}/planted")
  file(WRITE "${plant_dir}/planted/offences.cc"
       "void F() {\n  std::fprintf(stderr, \"x\");\n  const char* v = std::getenv(\"X\");\n"
       "  ::signal(SIGPIPE, SIG_IGN);\n  std::setlocale(LC_ALL, \"\");\n}\n"
       "void G() { std::cerr << 1; printf(\"y\"); }\n")
  set(root "${plant_dir}")
else()
  set(root "${SOURCE_DIR}/libsim")
endif()

file(GLOB_RECURSE sources RELATIVE "${root}" "${root}/*.cc" "${root}/*.h")
list(FILTER sources EXCLUDE REGEX "_test\\.cc$")
list(LENGTH sources n_sources)
if(n_sources EQUAL 0)
  message(FATAL_ERROR "no sources found under ${root}")
endif()

set(offences "")
set(fired "")
list(LENGTH rules n)
math(EXPR last "${n} - 1")
foreach(i RANGE 0 ${last} 3)
  math(EXPR j "${i} + 1")
  math(EXPR k "${i} + 2")
  list(GET rules ${i} name)
  list(GET rules ${j} regex)
  list(GET rules ${k} allowed)
  string(REPLACE "," ";" allowed "${allowed}")
  foreach(f IN LISTS sources)
    if("${f}" IN_LIST allowed)
      continue()
    endif()
    file(STRINGS "${root}/${f}" lines REGEX "${regex}")
    foreach(line IN LISTS lines)
      string(STRIP "${line}" line)
      if(line MATCHES "^//")  # a comment naming a call is not a call
        continue()
      endif()
      string(APPEND offences "  ${name}: libsim/${f}: ${line}\n")
      list(APPEND fired "${name}")
    endforeach()
  endforeach()
endforeach()

if(PLANT)
  foreach(i RANGE 0 ${last} 3)
    list(GET rules ${i} name)
    if(NOT "${name}" IN_LIST fired)
      file(REMOVE_RECURSE "${plant_dir}")
      message(FATAL_ERROR "rule '${name}' did not catch its planted offence:\n${offences}")
    endif()
  endforeach()
  file(REMOVE_RECURSE "${plant_dir}")
  message(STATUS "every rule caught its planted offence")
  return()
endif()
if(offences)
  message(FATAL_ERROR "libsim/ prints or touches process state (use base/log.h, base/user_env.h or an option):\n"
                      "${offences}")
endif()
message(STATUS "libsim/: ${n_sources} sources, none prints or touches process state outside the allow-lists")
