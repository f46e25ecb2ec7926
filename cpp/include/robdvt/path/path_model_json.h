// The path model file (JSON, written by `robdvt path fit`, python/robdvt/path/io.py):
//   {"format": "robdvt.path_model", "version": 1, "id": 0, "source": "coarse",
//    "path_length": s_N (m), "modulation_a": a,
//    "position_kernels": {"count": 41, "h": 3.0, "theta": 3.5}, "orientation_kernels": {...},
//    "weights_position": [[x weights], [y weights], [z weights]], "weights_orientation": [[...] × 3],
//    "x0": [3], "xg": [3], "eq0": [3], "eqg": [3], "qg": [w, x, y, z]}
// Numbers are written in shortest round-trip form, so a file reproduces a model bit for bit.
// Reading is strict JSON (RFC 8259: no comments, single quotes, NaN, Infinity, hex or YAML forms
// such as .inf, ~ or '3.0'; nothing after the object), every key known and given once, every
// number finite, integers written as integers. Not real-time (parsing, allocation, file I/O).
#pragma once

#include <string>

#include "robdvt/path/path_model.h"

namespace robdvt {

inline constexpr const char* kPathModelFormat = "robdvt.path_model";
inline constexpr int kPathModelFormatVersion = 1;

// Parses the file's text. Throws std::runtime_error naming the field ("field 'x0': expected 3
// numbers, got 2") or the place of a syntax error ("not valid JSON: line 3, column 7: ...").
// Only the schema is checked here; validate the model before use.
PathModelData pathModelDataFromJson(const std::string& text);

// Reads a file; errors are prefixed with its path ("model.json: field 'x0': ...").
PathModelData loadPathModelJson(const std::string& path);

// Throws std::invalid_argument if `data` is malformed (checkPathModelStructure).
std::string pathModelDataToJson(const PathModelData& data);

}  // namespace robdvt
