# Sanitizer builds: -DTERRACUT_SANITIZE=address,undefined (any list -fsanitize accepts)
# compiles and links every target after this point with those sanitizers, frame pointers and
# TERRACUT_SANITIZE_FLAGS, and makes the first report fatal. The tests see TERRACUT_SANITIZED
# (e.g. to skip address-space limits that ASan's shadow memory cannot live with). Used by
# tools/sanitize.sh, which builds such a tree beside the normal one.
set(TERRACUT_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined (empty: none)")
# Optimisation and debug level of a sanitizer tree, placed after the build type's flags (the
# last -O and -g win). AddressSanitizer's documentation asks for -O1 or higher for speed; -g1
# keeps the line tables, which is what a report's stack trace needs (file:line per frame). On
# 2 cores this builds in about half the time of -O2 -g (GCC 12: schema_table.cpp 48 -> 26 s,
# simulation.cpp 41 -> 21 s, cutting_model.cpp 22 -> 10 s): the ASan tree was 21 of CI's 40
# minutes. Give "-O1 -g" for local variables in a debugger.
set(TERRACUT_SANITIZE_FLAGS "-O1 -g1" CACHE STRING "Optimisation and debug flags of a sanitizer tree")
if(TERRACUT_SANITIZE)
  message(STATUS "terracut: building with -fsanitize=${TERRACUT_SANITIZE}")
  separate_arguments(terracut_sanitize_flags UNIX_COMMAND "${TERRACUT_SANITIZE_FLAGS}")
  add_compile_options(-fsanitize=${TERRACUT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all
                      ${terracut_sanitize_flags})
  add_link_options(-fsanitize=${TERRACUT_SANITIZE})
  add_compile_definitions(TERRACUT_SANITIZED=1)
endif()
