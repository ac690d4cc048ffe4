// A log Ocellus writes is accepted by can-utils: log2asc parses the candump -l format with the
// same code canplayer uses, and needs no CAN interface, so this runs on any host. Exits 77 (skipped)
// when can-utils is not installed, 1 on a failed check.
#include "can/candump_log.h"

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

using namespace ocellus::can;

namespace {

int failures = 0;

bool check(bool ok, const char* what)
{
    if (!ok) {
        std::printf("FAIL %s\n", what);
        ++failures;
    }
    return ok;
}

int shell(const std::string& command)
{
    // NOLINTNEXTLINE(concurrency-mt-unsafe): the test runs no other threads
    return std::system(command.c_str());
}

} // namespace

int main()
{
    if (shell("command -v log2asc >/dev/null 2>&1") != 0) {
        std::printf("skipped: log2asc (can-utils) not installed\n");
        return 77;
    }
    char dir_template[] = "/tmp/ocellus-candump-XXXXXX";
    if (!check(mkdtemp(dir_template) != nullptr, "mkdtemp(dir_template) != nullptr")) {
        return 1;
    }
    const std::string dir = dir_template;
    const std::string log_path = dir + "/ocellus.log";
    const std::string asc_path = dir + "/ocellus.asc";

    LogWriter w;
    if (!check(w.open(log_path, "can0") == 0, "w.open(log_path, \"can0\") == 0")) {
        return 1;
    }
    CanFrame a = make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF});
    a.t_ns = 1700000000000000000;
    CanFrame b = make_frame(0x1ABCDE, {0x11, 0x22});
    b.extended = true;
    b.t_ns = 1700000000100000000;
    CanFrame c = make_frame(0x456, {});
    c.rtr = true;
    c.t_ns = 1700000000200000000;
    CanFrame d = make_frame(0x7A, {});
    d.fd = true;
    d.brs = true;
    d.len = 12;
    d.data[0] = 0xCA;
    d.data[11] = 0xFE;
    d.t_ns = 1700000000300000000;
    CanFrame e;
    e.error = true;
    e.id = 0x40; // bus-off
    e.len = 8;
    e.t_ns = 1700000000400000000;
    for (const CanFrame& f : {a, b, c, d, e}) {
        if (!check(w.write(f) == 0, "w.write(f) == 0")) {
            return 1;
        }
    }
    if (!check(w.close() == 0, "w.close() == 0")) {
        return 1;
    }

    const std::string cmd = "log2asc -I '" + log_path + "' -O '" + asc_path + "' can0";
    if (!check(shell(cmd) == 0, "shell(cmd) == 0")) {
        return 1;
    }
    std::ifstream in(asc_path);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string asc = ss.str();
    check(asc.find("123             Rx   d 4 DE AD BE EF") != std::string::npos,
        "asc.find(\"123             Rx   d 4 DE AD BE EF\") != std::string::npos");
    check(asc.find("1ABCDEx") != std::string::npos, "asc.find(\"1ABCDEx\") != std::string::npos");
    check(asc.find("11 22") != std::string::npos, "asc.find(\"11 22\") != std::string::npos");
    check(asc.find("456             Rx   r") != std::string::npos,
        "asc.find(\"456             Rx   r\") != std::string::npos");
    check(asc.find("CANFD") != std::string::npos, "asc.find(\"CANFD\") != std::string::npos");
    check(asc.find("CA 00 00 00 00 00 00 00 00 00 00 FE") != std::string::npos,
        "asc.find(\"CA 00 00 00 00 00 00 00 00 00 00 FE\") != std::string::npos");
    check(asc.find("ErrorFrame") != std::string::npos, "asc.find(\"ErrorFrame\") != std::string::npos");
    check(asc.find("0.400000") != std::string::npos,
        "asc.find(\"0.400000\") != std::string::npos"); // timestamps relative to the first frame

    // And the file parses back into the same frames.
    std::ifstream again(log_path);
    std::stringstream text;
    text << again.rdbuf();
    const CanLog log = parse_log(text.str());
    check(log.problems.empty(), "log.problems.empty()");
    if (!check(log.records.size() == 5, "log.records.size() == 5")) {
        return 1;
    }
    check(log.records[3].frame == d, "log.records[3].frame == d");
    check(log.records[1].t_ns == b.t_ns, "log.records[1].t_ns == b.t_ns");

    (void)std::remove(log_path.c_str());
    (void)std::remove(asc_path.c_str());
    rmdir(dir.c_str());
    if (failures != 0) {
        std::printf("log2asc wrote:\n%s\n", asc.c_str());
    }
    std::printf("%s: %d failure(s)\n", failures == 0 ? "PASS" : "FAIL", failures);
    return failures == 0 ? 0 : 1;
}
