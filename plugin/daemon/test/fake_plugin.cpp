// A plugin the daemon must refuse: it speaks plugin API version QG_FAKE_VERSION only, or has
// no entry point at all (QG_FAKE_NO_ENTRY).
#include "quadgrasp/plugin.h"

#ifndef QG_FAKE_NO_ENTRY
extern "C" const qg_plugin_api* quadgrasp_plugin_entry(uint32_t) { return nullptr; }
extern "C" uint32_t quadgrasp_plugin_api_version(void) { return QG_FAKE_VERSION; }
#else
extern "C" int something_else(void) { return 0; }
#endif
