/* mrtb allocator plugin interface (C ABI). Stable across compilers: only C types cross the boundary.
 *
 * A plugin is a shared library exporting one function, MRTB_ALLOCATOR_ENTRY_SYMBOL, that returns a
 * pointer to a static mrtb_allocator_plugin. The host (the in-process runner, every mrtb-agent, and the
 * orchestrator when it loads a config) dlopen()s the file, looks the symbol up, and checks abi_version
 * and struct_size before it reads any other field. A mismatch is a one-line configuration error.
 *
 * One allocator instance (create) per robot per trial. The robot shell calls, always on one thread:
 *   choose_goal      when the robot has no goal or its goal became inactive (model.md §5.3 step 3);
 *   outbound         right after every choose_goal round and right after every move: the only place
 *                    where host->publish may be called; messages go out in the order published;
 *   receive          for every plugin message of a peer that the channel delivered (never one's own);
 *   recover_stalled  when the robot has had no goal for timing.stalled_allocation_recovery_s of virtual
 *                    time while tasks remain; return 1 after resetting (choose_goal follows at once).
 *
 * Rules that keep virtual-clock runs exact (the same tables in-process and over DDS, every time):
 *   - the only clock is view->now (virtual seconds); never read a wall or monotonic clock;
 *   - the only randomness is host->random (this robot's own stream, seeded from the trial seed and the
 *     robot id); no rand(), std::random_device, time-seeded or address-dependent generators;
 *   - decide only from the view, the bytes received and your own state; no world truth, no files, no
 *     globals shared between instances (each robot may live in its own process);
 *   - never throw or longjmp across these functions: return -1 with a one-line reason in `err`
 *     (the C++ helper in allocator_plugin.hpp does this); the trial then fails with that reason.
 * Plugin messages are opaque bytes (at most MRTB_PLUGIN_MSG_MAX_BYTES) carried on the data topic; each
 * names a channel category (MRTB_CHANNEL_*) whose protection rule (channel.protected) and loss
 * decisions apply to it. They are counted as allocation traffic under the topic name "plugin".
 */
#ifndef MRTB_PLUGIN_ALLOCATOR_PLUGIN_H
#define MRTB_PLUGIN_ALLOCATOR_PLUGIN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Bumped on every incompatible change of the structs or calls below. */
#define MRTB_ALLOCATOR_ABI_VERSION 1u
/* The API (documented behaviour) version of this header: major.minor. */
#define MRTB_ALLOCATOR_API_VERSION_MAJOR 1
#define MRTB_ALLOCATOR_API_VERSION_MINOR 1
#define MRTB_ALLOCATOR_ENTRY_SYMBOL "mrtb_allocator_plugin_entry"
#define MRTB_PLUGIN_MSG_MAX_BYTES 1024u
#define MRTB_PLUGIN_ERR_CAP 512u

/* Channel categories a plugin message may be treated as (the names channel.protected accepts). */
#define MRTB_CHANNEL_STATE 0u
#define MRTB_CHANNEL_COLLISION_INTENT 1u /* protected by default */
#define MRTB_CHANNEL_ACBBA_ENTRY 2u
#define MRTB_CHANNEL_PI_ENTRY 3u
#define MRTB_CHANNEL_PI_CLEAR_PATH 4u
#define MRTB_CHANNEL_HIPC_ENTRY 5u
#define MRTB_CHANNEL_COUNT 6u

#if defined(_WIN32)
#define MRTB_PLUGIN_EXPORT __declspec(dllexport)
#else
#define MRTB_PLUGIN_EXPORT __attribute__((visibility("default")))
#endif

typedef struct mrtb_cell {
  int32_t x, y;
} mrtb_cell;

/* What the allocator may see of its robot, valid for the duration of one call (read only). Bitmaps
 * have grid_side * grid_side entries indexed [y * grid_side + x]. The host allocates it; fields are
 * only ever added at the end (API minor versions), so a plugin built against an older header reads a
 * prefix of it. */
typedef struct mrtb_robot_view {
  int32_t rid; /* this robot, 0 .. robot_count-1 */
  int32_t robot_count;
  int32_t grid_side;
  mrtb_cell pos;
  mrtb_cell heading;         /* unit vector */
  double now;                /* virtual time of the current step, seconds: the only clock */
  const uint8_t* active;     /* 1 = task believed still to need a visit */
  const uint8_t* valid;      /* 1 = valid task: active, in bounds, not searched by me, not quarantined */
  const uint8_t* searched;   /* 1 = this robot has occupied the cell */
  const mrtb_cell* peers;    /* robot_count entries: last heard position (the planning view in choose_goal) */
  const uint8_t* peer_known; /* robot_count entries: 1 = peers[i] is known (0: never heard, and me) */
  const mrtb_cell* targets;  /* every scenario target, scenario order */
  int32_t target_count;
  int32_t has_current_goal;
  mrtb_cell current_goal;
  int32_t has_last_goal;
  mrtb_cell last_goal;
  /* API 1.1: 1 = the shell prevented a collision since the last choose_goal (model.md §5.3: it clears
   * the flag after every choose_goal); what the built-in allocators' collision trigger reads. */
  int32_t collision_avoidance_active;
} mrtb_robot_view;

/* Services of the host, valid for the duration of one call. */
typedef struct mrtb_host {
  void* ctx;
  /* Publish a plugin message (the bytes are copied). Only inside outbound. channel_category is one of
   * MRTB_CHANNEL_*. Returns 0, or -1 (outside outbound, too large, bad category). */
  int (*publish)(void* ctx, uint32_t channel_category, const uint8_t* data, uint32_t size);
  /* U[0, 1) from this robot's own stream (a CPython-compatible Mersenne Twister seeded from the trial
   * seed and the robot id; the world's stream is never touched). */
  double (*random)(void* ctx);
  /* Drop the current goal (the shell plans again at the next wake). Inside receive only. */
  void (*clear_current_goal)(void* ctx);
} mrtb_host;

typedef struct mrtb_param {
  const char* key;
  const char* value; /* the YAML scalar as written */
} mrtb_param;

/* Receives every effective parameter (defaults included) from resolve_params. */
typedef void (*mrtb_param_sink)(void* sink_ctx, const char* key, const char* value);

typedef struct mrtb_allocator_plugin {
  uint32_t abi_version; /* MRTB_ALLOCATOR_ABI_VERSION of the header the plugin was built with */
  uint32_t struct_size; /* sizeof(mrtb_allocator_plugin) */
  const char* name;     /* the tables' `algorithm` column, e.g. "GREEDY" */
  const char* version;  /* the plugin's own version, recorded with the library's SHA-256 in run.yaml and manifests */
  /* Validates allocator.params (n pairs) and emits the effective set through `sink`; returns 0, or -1
   * with a one-line reason in err (err_cap bytes). Called when a config is loaded, in every process. */
  int (*resolve_params)(const mrtb_param* params, uint32_t n, mrtb_param_sink sink, void* sink_ctx, char* err,
                        uint32_t err_cap);
  /* A fresh instance for one robot of one trial with the resolved params (created just before the
   * robot's first call); NULL with a reason in err (the trial fails with it). */
  void* (*create)(const mrtb_param* params, uint32_t n, int32_t bundle_length, char* err, uint32_t err_cap);
  void (*destroy)(void* self);
  /* 1: *goal is the new goal (must be an active task); 0: no goal; -1: error (reason in err). */
  int (*choose_goal)(void* self, const mrtb_robot_view* view, const mrtb_host* host, mrtb_cell* goal, char* err,
                     uint32_t err_cap);
  /* 0 or -1. May call host->publish. */
  int (*outbound)(void* self, const mrtb_robot_view* view, const mrtb_host* host, char* err, uint32_t err_cap);
  /* 0 or -1. A delivered plugin message of `sender`. */
  int (*receive)(void* self, const mrtb_robot_view* view, const mrtb_host* host, int32_t sender,
                 uint32_t channel_category, const uint8_t* data, uint32_t size, char* err, uint32_t err_cap);
  /* 1: reset (choose_goal is called again), 0: nothing to reset, -1: error. */
  int (*recover_stalled)(void* self, const mrtb_robot_view* view, const mrtb_host* host, char* err, uint32_t err_cap);
} mrtb_allocator_plugin;

/* The one symbol a plugin exports. */
typedef const mrtb_allocator_plugin* (*mrtb_allocator_plugin_entry_fn)(void);

#ifdef __cplusplus
}
#endif

#endif /* MRTB_PLUGIN_ALLOCATOR_PLUGIN_H */
