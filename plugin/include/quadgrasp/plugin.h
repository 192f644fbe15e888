/* quadgrasp plugin entry point: a C function table for hosts that dlopen libquadgrasp.so
 * (a Choreonoid-style host, the planner daemon). docs/plugin.md has the whole story.
 *
 *   void* lib = dlopen("libquadgrasp.so", RTLD_NOW | RTLD_LOCAL);
 *   qg_plugin_entry_fn entry = (qg_plugin_entry_fn)dlsym(lib, QG_PLUGIN_ENTRY_SYMBOL);
 *   const qg_plugin_api* api = entry(QG_PLUGIN_API_VERSION);
 *   if (!api) -> the library does not speak this API version (api_version_of() tells which)
 *   qg_planner* p = api->create("{\"model_roots\": [\"/models\"]}", err, sizeof err);
 *   api->load_object(p, bytes, n, &reply);   ... api->free_bytes(&reply);
 *   api->destroy(p);
 *
 * Requests and replies are the bus messages (the .lcm files in lcmtypes/, package quadgrasp), LCM-encoded
 * with their 8-byte fingerprint, exactly as they travel on the bus:
 *   load_object: object_load      -> object_status
 *   plan:        plan_request     -> grasp_plan
 *   render:      snapshot_request -> snapshot (PNG bytes inside)
 * Each call returns exactly one reply that echoes request_id and sender; a bad request is an
 * error reply (status + message), never a crash. The return value is QG_OK when `reply` holds
 * an encoded reply (whatever its status), or a QG_E_* code when no reply could be produced at
 * all (then `error` says why, when given). A planner handle is used by one thread at a time;
 * separate handles are independent.
 */
#ifndef QUADGRASP_PLUGIN_H
#define QUADGRASP_PLUGIN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Bump on any change of qg_plugin_api's layout or of a function's meaning. */
#define QG_PLUGIN_API_VERSION 1u
#define QG_PLUGIN_ENTRY_SYMBOL "quadgrasp_plugin_entry"
#define QG_PLUGIN_VERSION_SYMBOL "quadgrasp_plugin_api_version"

#define QG_OK 0
#define QG_E_ARGUMENT 1 /* a null pointer or a zero size where data is needed */
#define QG_E_DECODE 2   /* the request bytes could not be decoded at all, not even their header */
#define QG_E_INTERNAL 3 /* unexpected failure (out of memory, a bug) */

typedef struct qg_planner qg_planner;

/* A byte buffer the library allocated; release it with free_bytes. */
typedef struct qg_bytes {
  uint8_t* data;
  size_t size;
} qg_bytes;

typedef struct qg_plugin_api {
  uint32_t api_version;   /* == QG_PLUGIN_API_VERSION of the library */
  uint32_t struct_size;   /* sizeof(qg_plugin_api) of the library */
  const char* library_version; /* "0.1.0" */
  int64_t types_hash;     /* XOR of the fingerprints of the message types it was built with */

  /* config_json: "" or a JSON object (instance_id, model_roots, gripper_file, max_triangles,
   * max_objects, plan_cache, max_reply_bytes, max_image_side). NULL on failure, with the
   * reason in error (when error_size > 0). */
  qg_planner* (*create)(const char* config_json, char* error, size_t error_size);
  void (*destroy)(qg_planner* planner);

  int (*load_object)(qg_planner* planner, const void* request, size_t size, qg_bytes* reply,
                     char* error, size_t error_size);
  int (*plan)(qg_planner* planner, const void* request, size_t size, qg_bytes* reply,
              char* error, size_t error_size);
  int (*render)(qg_planner* planner, const void* request, size_t size, qg_bytes* reply,
                char* error, size_t error_size);
  void (*free_bytes)(qg_bytes* bytes);
} qg_plugin_api;

/* The entry point: the table for `api_version`, or NULL when the library does not speak it. */
typedef const qg_plugin_api* (*qg_plugin_entry_fn)(uint32_t api_version);
/* The API version the library speaks (for a clear message when the entry point says NULL). */
typedef uint32_t (*qg_plugin_version_fn)(void);

#if defined(_WIN32)
#define QG_PLUGIN_EXPORT __declspec(dllexport)
#else
#define QG_PLUGIN_EXPORT __attribute__((visibility("default")))
#endif

QG_PLUGIN_EXPORT const qg_plugin_api* quadgrasp_plugin_entry(uint32_t api_version);
QG_PLUGIN_EXPORT uint32_t quadgrasp_plugin_api_version(void);

#ifdef __cplusplus
}
#endif

#endif /* QUADGRASP_PLUGIN_H */
