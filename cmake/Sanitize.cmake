# Sanitizer builds: -DTERRACUT_SANITIZE=address,undefined (any list -fsanitize accepts)
# compiles and links every target after this point with those sanitizers, frame pointers and
# debug info, and makes the first report fatal. The tests see TERRACUT_SANITIZED (e.g. to skip
# address-space limits that ASan's shadow memory cannot live with). Used by
# tools/sanitize.sh, which builds such a tree beside the normal one.
set(TERRACUT_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined (empty: none)")
if(TERRACUT_SANITIZE)
  message(STATUS "terracut: building with -fsanitize=${TERRACUT_SANITIZE}")
  add_compile_options(-fsanitize=${TERRACUT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all -g)
  add_link_options(-fsanitize=${TERRACUT_SANITIZE})
  add_compile_definitions(TERRACUT_SANITIZED=1)
endif()
