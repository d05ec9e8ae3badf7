// What the self-contained pages (the report page, the live view, compare's page) share: text
// escaped for HTML, images inlined as data: URIs, and the check a headless browser reads back.
#pragma once

#include <filesystem>
#include <string>

namespace dispatcher {

std::string html_escape(const std::string& text);

// `v` with `digits` decimals, as the pages print numbers ("inf" for infinity).
std::string fixed(double v, int digits);

// `bytes` in base64 (RFC 4648, padded with '=').
std::string base64(const std::string& bytes);
// "data:MIME;base64,..." of `bytes`.
std::string data_uri(const std::string& bytes, const std::string& mime = "image/png");
// The same of a file's contents. Throws Error naming the file when it cannot be read.
std::string data_uri_of_file(const std::filesystem::path& path);

// A <script> for a page's <head>: once the page has loaded, the element with id "page-check"
// gets data-images, data-loaded and data-errors (images that did not load and script errors
// count as errors), and says the same in words. A page that changes later calls
// window.pageCheck() again.
extern const char* const kPageCheckScript;

// The element the script fills, for the end of a page's <body>.
extern const char* const kPageCheckElement;

}  // namespace dispatcher
