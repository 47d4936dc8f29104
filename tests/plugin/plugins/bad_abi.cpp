// Test plugin: a descriptor built for another ABI version (the host must refuse it before reading on).
#include "mrtb/plugin/allocator_plugin.h"

namespace {
const mrtb_allocator_plugin kBad = {MRTB_ALLOCATOR_ABI_VERSION + 998u,
                                    sizeof(mrtb_allocator_plugin),
                                    "BADABI",
                                    "0",
                                    nullptr,
                                    nullptr,
                                    nullptr,
                                    nullptr,
                                    nullptr,
                                    nullptr,
                                    nullptr};
}
extern "C" MRTB_PLUGIN_EXPORT const mrtb_allocator_plugin* mrtb_allocator_plugin_entry(void) { return &kBad; }
