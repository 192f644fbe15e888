// The C entry point (plugin/include/quadgrasp/plugin.h) over PlannerService: decodes the
// request bytes, serves them, encodes the reply. Nothing escapes as an exception.
#include "quadgrasp/plugin.h"

#include "service/service.hpp"

#include <qgbus.hpp>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

struct qg_planner {
  quadgrasp::PlannerService service;
  explicit qg_planner(quadgrasp::ServiceConfig c) : service(std::move(c)) {}
};

namespace {

void set_error(char* error, size_t size, const std::string& what) {
  if (!error || size == 0) return;
  const size_t n = std::min(size - 1, what.size());
  std::memcpy(error, what.data(), n);
  error[n] = '\0';
}

int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch()).count();
}

template <class Msg>
int encode_reply(const Msg& m, qg_bytes* reply, char* error, size_t error_size) {
  const int n = m.getEncodedSize();
  auto* data = static_cast<uint8_t*>(std::malloc(static_cast<size_t>(n > 0 ? n : 1)));
  if (!data) {
    set_error(error, error_size, "out of memory for a reply of " + std::to_string(n) + " bytes");
    return QG_E_INTERNAL;
  }
  if (m.encode(data, 0, n) != n) {
    std::free(data);
    set_error(error, error_size, "could not encode the reply");
    return QG_E_INTERNAL;
  }
  reply->data = data;
  reply->size = static_cast<size_t>(n);
  return QG_OK;
}

// Decode Req, call serve(req) -> Rep; on undecodable bytes build an error Rep from the prefix.
template <class Req, class Rep, class Serve>
int serve_bytes(qg_planner* p, const void* request, size_t size, qg_bytes* reply, char* error,
                size_t error_size, Serve serve) noexcept {
  try {
    if (!p || !reply || (!request && size > 0)) {
      set_error(error, error_size, "null planner, request or reply pointer");
      return QG_E_ARGUMENT;
    }
    reply->data = nullptr;
    reply->size = 0;
    if (size > static_cast<size_t>(INT32_MAX)) {
      set_error(error, error_size, "request of " + std::to_string(size) + " bytes is too large");
      return QG_E_ARGUMENT;
    }
    const int len = static_cast<int>(size);
    Req req{};
    if (qgbus::decode(req, request, len) < 0) {
      qgbus::RequestPrefix pre;
      const std::string why = qgbus::decode_problem<Req>(request, len);
      if (!qgbus::read_request_prefix(request, len, pre)) {
        set_error(error, error_size, "cannot decode the request, not even its request_id and sender: " + why);
        return QG_E_DECODE;
      }
      Rep rep{};
      rep.utime = now_us();
      rep.request_id = pre.request_id;
      rep.sender = pre.sender;
      rep.responder = p->service.config().instance_id;
      rep.status = quadgrasp::status::ERROR_BAD_REQUEST;
      rep.message = "cannot decode the request: " + why;
      return encode_reply(rep, reply, error, error_size);
    }
    const Rep rep = serve(p->service, req);
    return encode_reply(rep, reply, error, error_size);
  } catch (const std::bad_alloc&) {
    set_error(error, error_size, "out of memory");
    return QG_E_INTERNAL;
  } catch (const std::exception& e) {
    set_error(error, error_size, std::string("internal error: ") + e.what());
    return QG_E_INTERNAL;
  } catch (...) {
    set_error(error, error_size, "internal error (unknown exception)");
    return QG_E_INTERNAL;
  }
}

qg_planner* api_create(const char* config_json, char* error, size_t error_size) noexcept {
  try {
    quadgrasp::ServiceConfig c = quadgrasp::ServiceConfig::from_json(config_json ? config_json : "");
    return new qg_planner(std::move(c));
  } catch (const std::exception& e) {
    set_error(error, error_size, e.what());
  } catch (...) {
    set_error(error, error_size, "internal error (unknown exception) while creating the planner");
  }
  return nullptr;
}

void api_destroy(qg_planner* p) noexcept { delete p; }

int api_load(qg_planner* p, const void* req, size_t n, qg_bytes* reply, char* err, size_t errn) noexcept {
  return serve_bytes<quadgrasp::object_load, quadgrasp::object_status>(
      p, req, n, reply, err, errn, [](quadgrasp::PlannerService& s, const quadgrasp::object_load& r) { return s.load(r); });
}

int api_plan(qg_planner* p, const void* req, size_t n, qg_bytes* reply, char* err, size_t errn) noexcept {
  return serve_bytes<quadgrasp::plan_request, quadgrasp::grasp_plan>(
      p, req, n, reply, err, errn, [](quadgrasp::PlannerService& s, const quadgrasp::plan_request& r) { return s.plan(r); });
}

int api_render(qg_planner* p, const void* req, size_t n, qg_bytes* reply, char* err, size_t errn) noexcept {
  return serve_bytes<quadgrasp::snapshot_request, quadgrasp::snapshot>(
      p, req, n, reply, err, errn,
      [](quadgrasp::PlannerService& s, const quadgrasp::snapshot_request& r) { return s.snapshot(r); });
}

void api_free(qg_bytes* b) noexcept {
  if (!b) return;
  std::free(b->data);
  b->data = nullptr;
  b->size = 0;
}

const qg_plugin_api kApiV1 = {
    QG_PLUGIN_API_VERSION, sizeof(qg_plugin_api), QG_VERSION_STRING, 0,
    api_create, api_destroy, api_load, api_plan, api_render, api_free,
};

}  // namespace

extern "C" const qg_plugin_api* quadgrasp_plugin_entry(uint32_t api_version) {
  if (api_version != QG_PLUGIN_API_VERSION) return nullptr;
  // types_hash is not a constant expression: fill it in a copy on first use.
  static const qg_plugin_api api = [] {
    qg_plugin_api a = kApiV1;
    a.types_hash = qgbus::types_hash();
    return a;
  }();
  return &api;
}

extern "C" uint32_t quadgrasp_plugin_api_version(void) { return QG_PLUGIN_API_VERSION; }
