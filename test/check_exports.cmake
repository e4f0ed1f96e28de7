# ctest: the shipped libtandem.so exports no symbol of the research harnesses (namespace
# tandem::eval: the evaluation, the ProMP baseline, the synthetic generator; they are the static
# library tandem_eval). Run as: cmake -DNM=<nm> -DLIB=<libtandem.so> -P check_exports.cmake
# Without nm the test prints "SKIPPED" (the test's SKIP_REGULAR_EXPRESSION).
if(NOT NM OR NOT EXISTS "${NM}")
  message("SKIPPED: no nm program to list libtandem's symbols")
  return()
endif()
execute_process(COMMAND "${NM}" -D -C --defined-only "${LIB}"
  OUTPUT_VARIABLE symbols RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} failed on ${LIB}: ${err}")
endif()
# The listing must be a real one: the library's own entry points are in it.
foreach(expected "tandem_model_load" "tandem::model::load_bundle")
  string(FIND "${symbols}" "${expected}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "${NM} -DC ${LIB} does not list ${expected}: not the symbol table expected")
  endif()
endforeach()
string(REGEX MATCHALL "[^\n]*tandem::eval::[^\n]*" eval_symbols "${symbols}")
list(LENGTH eval_symbols n)
if(n GREATER 0)
  list(SUBLIST eval_symbols 0 5 first)
  string(REPLACE ";" "\n  " first "${first}")
  message(FATAL_ERROR "${LIB} exports ${n} tandem::eval symbol(s), e.g.\n  ${first}\n"
                      "(eval/ belongs to the static library tandem_eval, not to libtandem)")
endif()
message("libtandem exports no tandem::eval symbol")
