#include "dispatcher/core/html.h"

#include "dispatcher/core/errors.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <sstream>

namespace dispatcher {

std::string html_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string fixed(double v, int digits) { return fmt::format("{:.{}f}", v, digits); }

std::string base64(const std::string& bytes) {
  static const char digits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    std::uint32_t v = 0;
    for (size_t k = 0; k < 3; ++k)
      v = v << 8 | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    for (size_t k = 0; k < 4; ++k) out += k <= n ? digits[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

std::string data_uri(const std::string& bytes, const std::string& mime) {
  return "data:" + mime + ";base64," + base64(bytes);
}

std::string data_uri_of_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  if (!in) throw Error(path.string() + ": cannot read it back for the page");
  return data_uri(s.str());
}

const char* const kPageCheckScript = R"JS(<script>
// Checks that every image loaded and no script failed; the result is the #page-check element.
var pageErrors = [];
window.onerror = function (message) { pageErrors.push(String(message)); };
window.pageCheck = function () {
  var images = document.getElementsByTagName('img'), loaded = 0, broken = [];
  for (var i = 0; i < images.length; ++i)
    if (images[i].complete && images[i].naturalWidth > 0) ++loaded;
    else broken.push('image ' + (images[i].alt || i) + ' did not load');
  var errors = pageErrors.concat(broken), check = document.getElementById('page-check');
  if (!check) return;
  check.setAttribute('data-images', images.length);
  check.setAttribute('data-loaded', loaded);
  check.setAttribute('data-errors', errors.length);
  check.textContent = 'images loaded: ' + loaded + ' of ' + images.length + '; errors: ' +
      (errors.length ? errors.join('; ') : 'none');
};
window.addEventListener('load', window.pageCheck);
</script>
)JS";

const char* const kPageCheckElement = "<p id=\"page-check\">the page check did not run</p>\n";

}  // namespace dispatcher
