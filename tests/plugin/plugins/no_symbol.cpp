// Test plugin: a shared library without the entry symbol.
extern "C" __attribute__((visibility("default"))) int mrtb_something_else(void) { return 42; }
