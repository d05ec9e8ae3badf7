#include "dispatcher/core/html.h"

#include "dispatcher/core/errors.h"

#include <OpenImageIO/strutil.h>
#include <fmt/format.h>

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

std::string data_uri(const std::string& bytes, const std::string& mime) {
  return "data:" + mime + ";base64," + OIIO::Strutil::base64_encode(bytes);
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
