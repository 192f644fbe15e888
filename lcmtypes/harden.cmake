# cmake -DDIR=<generated C++ folder> -P harden.cmake: lcm-gen 1.4's C++ decode of a string checks
# only that its length is not longer than the rest of the buffer; a length of 0 or below passes,
# and `assign(p, len - 1)` then throws (0) or, for INT_MIN (len - 1 wraps to INT_MAX), reads 2 GB
# past the buffer and crashes the process (found by tests/cpp/fuzz_readers.cpp, issue 17). Every
# such check is made to refuse a length below 1 (an encoded string always has its NUL). And a
# variable-length array is resized to its count before its elements are read: a count of 2^31
# in a 100-byte message allocated and zeroed 16 GB (a mesh's xyz). Every element takes at least
# one byte of the buffer, so a count above the bytes left (or below 0) is refused first.
file(GLOB _headers "${DIR}/quadgrasp/*.hpp")
foreach(_h ${_headers})
  file(READ "${_h}" _text)
  string(REGEX REPLACE "if\\(([A-Za-z0-9_]+) > maxlen - pos\\) return -1;"
         "if(\\1 < 1 || \\1 > maxlen - pos) return -1;" _fixed "${_text}")
  string(REGEX REPLACE "([ \t]*)this->([A-Za-z0-9_]+)\\.resize\\(this->([A-Za-z0-9_]+)\\);"
         "\\1if(this->\\3 < 0 || this->\\3 > maxlen - pos) return -1;\n\\1this->\\2.resize(this->\\3);"
         _fixed "${_fixed}")
  if(NOT _fixed STREQUAL _text)
    file(WRITE "${_h}" "${_fixed}")
  endif()
endforeach()
