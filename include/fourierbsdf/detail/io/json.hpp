#pragma once

// The little JSON the .fbsdf metadata needs (docs/format.md section 6): a
// validator of UTF-8 text holding one JSON value (RFC 8259), and the quoting
// of a string.

#include <cctype>
#include <cstddef>
#include <cstdint>
#include <string>

namespace fbsdf {
namespace json {

// True when s is valid UTF-8 (no overlong forms, no surrogates, <= U+10FFFF).
inline bool valid_utf8(const std::string &s, size_t &bad_at) {
    const unsigned char *p = reinterpret_cast<const unsigned char *>(s.data());
    const size_t n = s.size();
    for (size_t k = 0; k < n;) {
        unsigned char c = p[k];
        size_t len = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
        if (len == 0 || k + len > n) {
            bad_at = k;
            return false;
        }
        uint32_t cp = len == 1 ? c : len == 2 ? (c & 0x1fu) : len == 3 ? (c & 0x0fu) : (c & 0x07u);
        for (size_t j = 1; j < len; ++j) {
            if ((p[k + j] >> 6) != 2) {
                bad_at = k;
                return false;
            }
            cp = (cp << 6) | (p[k + j] & 0x3fu);
        }
        static const uint32_t min_cp[5] = {0, 0, 0x80, 0x800, 0x10000};
        if (cp < min_cp[len] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
            bad_at = k;
            return false;
        }
        k += len;
    }
    return true;
}

namespace detail {
struct Parser {
    const std::string &s;
    size_t k = 0;
    int depth = 0;
    void ws() {
        while (k < s.size() && (s[k] == ' ' || s[k] == '\t' || s[k] == '\n' || s[k] == '\r'))
            ++k;
    }
    bool lit(const char *w) {
        size_t m = 0;
        while (w[m])
            ++m;
        if (s.compare(k, m, w) != 0)
            return false;
        k += m;
        return true;
    }
    bool digits() {
        size_t b = k;
        while (k < s.size() && s[k] >= '0' && s[k] <= '9')
            ++k;
        return k > b;
    }
    bool number() {
        if (k < s.size() && s[k] == '-')
            ++k;
        if (k < s.size() && s[k] == '0')
            ++k;
        else if (!digits())
            return false;
        if (k < s.size() && s[k] == '.') {
            ++k;
            if (!digits())
                return false;
        }
        if (k < s.size() && (s[k] == 'e' || s[k] == 'E')) {
            ++k;
            if (k < s.size() && (s[k] == '+' || s[k] == '-'))
                ++k;
            if (!digits())
                return false;
        }
        return true;
    }
    bool string() {
        if (k >= s.size() || s[k] != '"')
            return false;
        for (++k; k < s.size(); ++k) {
            unsigned char c = static_cast<unsigned char>(s[k]);
            if (c == '"') {
                ++k;
                return true;
            }
            if (c < 0x20)
                return false;
            if (c == '\\') {
                if (++k >= s.size())
                    return false;
                char e = s[k];
                if (e == 'u') {
                    for (int j = 0; j < 4; ++j) {
                        if (++k >= s.size() || !std::isxdigit(static_cast<unsigned char>(s[k])))
                            return false;
                    }
                } else if (std::string("\"\\/bfnrt").find(e) == std::string::npos) {
                    return false;
                }
            }
        }
        return false;
    }
    bool value() {
        if (++depth > 64)
            return false;
        ws();
        bool ok;
        if (k >= s.size())
            ok = false;
        else if (s[k] == '{')
            ok = container('}', true);
        else if (s[k] == '[')
            ok = container(']', false);
        else if (s[k] == '"')
            ok = string();
        else if (s[k] == 't')
            ok = lit("true");
        else if (s[k] == 'f')
            ok = lit("false");
        else if (s[k] == 'n')
            ok = lit("null");
        else
            ok = number();
        --depth;
        ws();
        return ok;
    }
    bool container(char close, bool object) {
        ++k;
        ws();
        if (k < s.size() && s[k] == close) {
            ++k;
            return true;
        }
        for (;;) {
            if (object) {
                ws();
                if (!string())
                    return false;
                ws();
                if (k >= s.size() || s[k] != ':')
                    return false;
                ++k;
            }
            if (!value())
                return false;
            if (k < s.size() && s[k] == ',') {
                ++k;
                continue;
            }
            if (k < s.size() && s[k] == close) {
                ++k;
                return true;
            }
            return false;
        }
    }
};
}  // namespace detail

// True when s is exactly one JSON object (surrounding whitespace allowed);
// on failure `error_at` is the byte offset where parsing stopped.
inline bool valid_object(const std::string &s, size_t &error_at) {
    detail::Parser p{s};
    p.ws();
    if (p.k >= s.size() || s[p.k] != '{') {
        error_at = p.k;
        return false;
    }
    bool ok = p.value() && p.k == s.size();
    error_at = p.k;
    return ok;
}

// s as a JSON string literal (quotes included); s must be valid UTF-8.
inline std::string quote(const std::string &s) {
    std::string out = "\"";
    static const char hex[] = "0123456789abcdef";
    for (char ch : s) {
        unsigned char c = static_cast<unsigned char>(ch);
        if (c == '"' || c == '\\') {
            out += '\\';
            out += ch;
        } else if (c == '\n') {
            out += "\\n";
        } else if (c == '\t') {
            out += "\\t";
        } else if (c == '\r') {
            out += "\\r";
        } else if (c < 0x20) {
            out += "\\u00";
            out += hex[c >> 4];
            out += hex[c & 15];
        } else {
            out += ch;
        }
    }
    return out + "\"";
}

}  // namespace json
}  // namespace fbsdf
