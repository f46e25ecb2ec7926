// Command authentication for Python (lcm/message_auth.h): the controller's own check, so that a
// test can hold Python's signing (robdvt/runtime/session_key.py) to it.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <stdexcept>
#include <string>

#include "binders.h"
#include "robdvt/lcm/message_auth.h"

namespace py = pybind11;

namespace robdvt::bindings {

void bindMessageAuth(py::module_& m) {
  py::class_<MessageAuthenticator>(m, "MessageAuthenticator",
                                   "The controller's check of an authenticated message: MAC under "
                                   "the session key, then the sender's counter on the channel.")
      .def(py::init([](const py::bytes& key) {
             const std::string bytes = key;
             if (bytes.size() != kSessionKeyBytes) {
               throw std::invalid_argument("session key: expected 32 bytes, got " +
                                           std::to_string(bytes.size()));
             }
             SessionKey session_key{};
             std::memcpy(session_key.data(), bytes.data(), session_key.size());
             return MessageAuthenticator(session_key);
           }),
           py::arg("key"))
      .def(
          "check",
          [](MessageAuthenticator& self, const std::string& channel, const py::bytes& data) {
            const std::string bytes = data;
            const MessageAuthenticator::Result result = self.check(channel, bytes.data(), bytes.size());
            return py::make_tuple(rejectionKindName(result.kind), result.reason);
          },
          py::arg("channel"), py::arg("data"),
          "(kind name, reason): 'none' if authentic, else 'unauthenticated' or 'replayed'.");
}

}  // namespace robdvt::bindings
