#include "core/yaml_subset.h"

#include "core/lines.h"
#include "core/text_file.h"

#include <charconv>
#include <exception>
#include <utility>

namespace ocellus::yaml {

namespace {

std::string_view trim(std::string_view s)
{
    const std::size_t b = s.find_first_not_of(" \t\r");
    return b == std::string_view::npos ? std::string_view() : s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// The line without its comment: a '#' at its start or after a blank, outside quotes.
std::string_view strip_comment(std::string_view line)
{
    char quote = 0;
    for (std::size_t i = 0; i < line.size(); ++i) {
        const char c = line[i];
        if (quote != 0) {
            quote = c == quote ? 0 : quote;
        } else if (c == '"' || c == '\'') {
            quote = c;
        } else if (c == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
            return line.substr(0, i);
        }
    }
    return line;
}

bool unquote(std::string_view t, std::string* out, std::string* why)
{
    t = trim(t);
    if (t.empty() || (t.front() != '"' && t.front() != '\'')) {
        out->assign(t);
        return true;
    }
    const char q = t.front();
    if (t.size() < 2 || t.back() != q) {
        *why = "unterminated quoted string";
        return false;
    }
    out->clear();
    for (std::size_t i = 1; i + 1 < t.size(); ++i) {
        if (q == '"' && t[i] == '\\' && i + 2 < t.size()) {
            ++i;
            out->push_back(t[i] == 'n' ? '\n' : (t[i] == 't' ? '\t' : t[i]));
        } else if (q == '\'' && t[i] == '\'' && i + 2 < t.size() && t[i + 1] == '\'') {
            out->push_back('\'');
            ++i;
        } else {
            out->push_back(t[i]);
        }
    }
    return true;
}

// Splits "key: rest" at the first ": " (or a ':' ending the line). false when there is none.
// A plain key: letters, digits and "_-./" only (what camera files use); YAML's indicators, quotes and
// flow brackets in a key are outside the subset (OpenCV's reader throws on some of them).
bool plain_key(std::string_view k)
{
    if (k.empty()) {
        return false;
    }
    for (const char c : k) {
        const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
            c == '-' || c == '.' || c == '/';
        if (!ok) {
            return false;
        }
    }
    return k.front() != '-' && k.front() != '.';
}

bool split_key(std::string_view t, std::string_view* key, std::string_view* rest)
{
    for (std::size_t i = 0; i < t.size(); ++i) {
        if (t[i] == ':' && (i + 1 == t.size() || t[i + 1] == ' ' || t[i + 1] == '\t')) {
            *key = trim(t.substr(0, i));
            *rest = trim(t.substr(i + 1));
            return plain_key(*key);
        }
    }
    return false;
}

bool parse_list_items(std::string_view body, std::vector<std::string>* items, std::string* why)
{
    items->clear();
    if (trim(body).empty()) {
        return true;
    }
    std::size_t start = 0;
    for (;;) {
        const std::size_t comma = body.find(',', start);
        std::string item;
        if (!unquote(body.substr(start, comma == std::string_view::npos ? body.npos : comma - start), &item, why)) {
            return false;
        }
        items->push_back(std::move(item));
        if (comma == std::string_view::npos) {
            return true;
        }
        start = comma + 1;
    }
}

} // namespace

const Value* find(const Map& map, std::string_view key)
{
    for (const Entry& e : map) {
        if (e.key == key) {
            return &e.value;
        }
    }
    return nullptr;
}

bool parse(std::string_view text, Map* root, std::string* why)
{
    root->clear();
    Map* target = nullptr; // where a value finished now goes: root, or the open mapping
    Value* open_map = nullptr; // the value of a bare "key:" whose indented lines follow
    std::string list_key; // a [list] spanning lines: its key and the text so far
    std::string list_text;
    Map* list_target = nullptr;
    bool in_list = false;
    int list_line = 0;
    bool ok = true;
    const auto fail = [&](int line_no, const std::string& what) {
        *why = "line " + std::to_string(line_no) + ": " + what;
        ok = false;
        return false;
    };
    const auto add = [&](Map* map, std::string key, Value value, int line_no) {
        if (find(*map, key) != nullptr) {
            return fail(line_no, "duplicate key \"" + key + "\"");
        }
        map->push_back(Entry {std::move(key), std::move(value)});
        return true;
    };
    // Text of an open [list] up to its ']', which closes it.
    const auto list_part = [&](std::string_view part, int line_no) {
        const std::size_t close = part.find(']');
        const std::size_t nested = part.find('[');
        if (nested != std::string_view::npos && (close == std::string_view::npos || nested < close)) {
            return fail(line_no, list_key + ": nested lists are not supported");
        }
        list_text.append(part.substr(0, close));
        if (close == std::string_view::npos) {
            list_text += ' ';
            return true;
        }
        if (!trim(part.substr(close + 1)).empty()) {
            return fail(line_no, list_key + ": text after the closing ']'");
        }
        in_list = false;
        Value v;
        v.kind = Value::Kind::List;
        std::string err;
        if (!parse_list_items(list_text, &v.items, &err)) {
            return fail(list_line, list_key + ": " + err);
        }
        return add(list_target, list_key, std::move(v), list_line);
    };
    // The value after "key:" (not empty): a scalar, or a list that may go on over the next lines.
    const auto value_of = [&](Map* map, std::string_view key, std::string_view rest, int line_no) {
        if (rest.front() == '{') {
            return fail(line_no, "flow mappings ({...}) are not supported");
        }
        if (rest.front() == '[') {
            in_list = true;
            list_key.assign(key);
            list_text.clear();
            list_target = map;
            list_line = line_no;
            return list_part(rest.substr(1), line_no);
        }
        Value v;
        std::string err;
        if (!unquote(rest, &v.scalar, &err)) {
            return fail(line_no, std::string(key) + ": " + err);
        }
        return add(map, std::string(key), std::move(v), line_no);
    };
    for_each_line(text, [&](std::string_view raw, int line_no) {
        const std::string_view line = strip_comment(raw);
        const std::string_view t = trim(line);
        if (in_list) {
            return list_part(t, line_no);
        }
        if (t.empty() || t.front() == '%' || t == "---" || t == "...") {
            return true;
        }
        std::size_t indent = 0;
        while (indent < line.size() && line[indent] == ' ') {
            ++indent;
        }
        if (indent < line.size() && line[indent] == '\t') {
            return fail(line_no, "tab in the indentation");
        }
        if (t.front() == '-') {
            return fail(line_no, "block lists (- item) are not supported; write [a, b]");
        }
        std::string_view key;
        std::string_view rest;
        if (!split_key(t, &key, &rest)) {
            return fail(line_no, "expected \"key: value\"");
        }
        if (indent == 0) {
            open_map = nullptr;
            target = root;
        } else if (open_map == nullptr) {
            return fail(line_no, "unexpected indentation");
        } else {
            target = &open_map->map;
        }
        std::string_view tag;
        if (rest.size() > 2 && rest.substr(0, 2) == "!!" && rest.find_first_of(" \t") == std::string_view::npos) {
            tag = rest; // "key: !!opencv-matrix": a tagged mapping follows
        } else if (!rest.empty()) {
            return value_of(target, key, rest, line_no);
        }
        if (indent != 0) {
            return fail(line_no, std::string(key) + ": nested mappings go one level deep");
        }
        Value v;
        v.kind = Value::Kind::Mapping;
        v.tag.assign(tag);
        if (!add(root, std::string(key), std::move(v), line_no)) {
            return false;
        }
        open_map = &root->back().value;
        return true;
    });
    if (ok && in_list) {
        return fail(list_line, list_key + ": the list has no closing ']'");
    }
    return ok;
}

namespace {

bool whole_number(std::string_view t, long long max, long long* out)
{
    long long v = 0;
    const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (ec != std::errc() || end != t.data() + t.size() || v < 1 || v > max) {
        return false;
    }
    *out = v;
    return true;
}

// An OpenCV matrix (`!!opencv-matrix`: rows, cols, dt, data) whose data holds exactly rows x cols x
// channels numbers, so that reading it allocates only what the file holds (a mangled rows: 100000
// would otherwise make OpenCV allocate gigabytes).
bool check_matrix(const Entry& e, std::string* why)
{
    constexpr long long kMaxSide = 1 << 20;
    const Map& m = e.value.map;
    const Value* rows = find(m, "rows");
    const Value* cols = find(m, "cols");
    const Value* dt = find(m, "dt");
    const Value* data = find(m, "data");
    long long r = 0;
    long long c = 0;
    if (rows == nullptr || cols == nullptr || !whole_number(rows->scalar, kMaxSide, &r) ||
        !whole_number(cols->scalar, kMaxSide, &c)) {
        *why = e.key + ": rows and cols must be whole numbers from 1 to " + std::to_string(kMaxSide);
        return false;
    }
    long long channels = 1;
    if (dt == nullptr || dt->scalar.empty()) {
        *why = e.key + ": dt (the element type) is missing";
        return false;
    }
    if (dt->scalar.size() > 1 &&
        !whole_number(std::string_view(dt->scalar).substr(0, dt->scalar.size() - 1), 4, &channels)) {
        *why = e.key + ": dt \"" + dt->scalar + "\" is not an element type";
        return false;
    }
    if (data == nullptr || data->kind != Value::Kind::List) {
        *why = e.key + ": data must be a [list]";
        return false;
    }
    if (static_cast<long long>(data->items.size()) != r * c * channels) {
        *why = e.key + ": " + std::to_string(r) + "x" + std::to_string(c) + "x" + std::to_string(channels) +
            " elements but data holds " + std::to_string(data->items.size());
        return false;
    }
    return true;
}

// The subset check of a whole document: not empty, no NUL, matrices consistent.
bool check_text(const std::string& text, const std::string& name, std::string* why)
{
    if (text.find('\0') != std::string::npos) {
        *why = name + ": contains a NUL byte";
        return false;
    }
    Map root;
    std::string what;
    if (!parse(text, &root, &what)) {
        *why = name + ": " + what;
        return false;
    }
    if (root.empty()) {
        *why = name + ": no YAML mapping";
        return false;
    }
    for (const Entry& e : root) {
        if (e.value.kind != Value::Kind::Mapping) {
            continue;
        }
        // OpenCV reads a matrix from a mapping with these keys whether it is tagged or not.
        const Map& m = e.value.map;
        const bool matrix_keys = find(m, "rows") != nullptr || find(m, "cols") != nullptr || find(m, "dt") != nullptr ||
            find(m, "data") != nullptr;
        if (e.value.tag.empty() && !matrix_keys) {
            continue;
        }
        if (!e.value.tag.empty() && e.value.tag != "!!opencv-matrix") {
            *why = name + ": " + e.key + ": only !!opencv-matrix is supported, not " + e.value.tag;
            return false;
        }
        if (!check_matrix(e, &what)) {
            *why = name + ": ";
            *why += what;
            return false;
        }
    }
    return true;
}

} // namespace

bool read_checked(const std::string& path, std::size_t max_bytes, std::string* text, std::string* why)
{
    return read_text_file(path, max_bytes, text, why) && check_text(*text, path, why);
}

bool open_file_storage(const std::string& path, cv::FileStorage* fs, std::string* why)
{
    constexpr std::size_t kMaxBytes = 4u << 20;
    std::string text;
    return read_text_file(path, kMaxBytes, &text, why) && open_storage_text(std::move(text), path, fs, why);
}

bool open_storage_text(std::string text, const std::string& name, cv::FileStorage* fs, std::string* why)
{
    if (!check_text(text, name, why)) {
        return false;
    }
    // FileStorage picks its YAML parser from the %YAML directive when reading from memory.
    if (trim(text).substr(0, 5) != "%YAML") {
        text.insert(0, "%YAML:1.0\n");
    }
    try {
        if (!fs->open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY) || !fs->isOpened()) {
            *why = name + ": not an OpenCV FileStorage YAML document";
            return false;
        }
    } catch (const std::exception& e) { // cv::Exception, and std::length_error from inside OpenCV's parser
        *why = name + ": OpenCV's FileStorage cannot read it: " + e.what();
        return false;
    }
    return true;
}

} // namespace ocellus::yaml
