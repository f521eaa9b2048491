// examples/progress.hpp: progress output that fits where it goes, for every example.
//
// On a terminal, a bar redrawn in place with '\r' (at most every 0.25 s). Anywhere else (a log file,
// a pipe, CI) one plain line every `line_every` seconds, so a redirected 5-minute run leaves a few
// dozen readable lines, not a megabyte of overwritten bar frames. quiet: nothing at all.
//   Progress bar(stdout, cfg.steps, {.quiet = args.quiet});
//   if (bar.due()) bar.show(steps, "episode reward 1.23  aux loss 0.0123");
//   bar.interrupt(); std::printf("eval ...\n");   // ends a drawn bar's line first
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include <unistd.h>

// Outside Progress: a nested struct's member initializers cannot serve the enclosing class's default argument.
struct ProgressOptions {
    bool quiet = false;
    double line_every = 10;      // seconds between plain lines (not a terminal)
    double redraw_every = 0.25;  // seconds between bar redraws (a terminal)
    const char* unit = "steps";
};

class Progress {
public:
    using Options = ProgressOptions;

    // `start` units are already done (a resumed run): the rate and ETA count only this run's work.
    Progress(std::FILE* out, std::uint64_t total, Options o = {}, std::uint64_t start = 0)
        : out_(out), total_(total), start_(start), opt_(o), terminal_(out && ::isatty(::fileno(out)) != 0), t0_(clock::now()) {}
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;
    ~Progress() { interrupt(); }

    bool terminal() const noexcept { return terminal_; }

    // Whether show() would print now: lets the caller skip formatting its extra text.
    bool due() const noexcept { return !opt_.quiet && out_ && seconds() >= next_; }

    // Reports `done` of total; `extra` follows the rate ("episode reward 1.23  aux loss 0.0123").
    void show(std::uint64_t done, std::string_view extra = {})
    {
        if (!due()) return;
        const double secs = seconds();
        next_ = secs + (terminal_ ? opt_.redraw_every : opt_.line_every);
        const double rate = double(done > start_ ? done - start_ : 0) / std::max(secs, 1e-9);
        const double left = double(total_ > done ? total_ - done : 0);
        const std::string eta = rate > 0 ? duration(left / rate) : "-";
        const int pct = total_ ? int(100.0 * double(std::min(done, total_)) / double(total_)) : 100;
        char head[160];
        std::string line;
        if (terminal_) {
            const int width = 30, filled = total_ ? int(width * double(std::min(done, total_)) / double(total_)) : width;
            std::snprintf(head, sizeof head, "[%-*s] %llu/%llu %s  %.1f %s/s", width, std::string(std::size_t(filled), '#').c_str(),
                          (unsigned long long)done, (unsigned long long)total_, opt_.unit, rate, opt_.unit);
            line = "\r" + std::string(head);
            if (!extra.empty()) line += "  " + std::string(extra);
            line += "  ETA " + eta;
            // Pad over the rest of a longer previous frame.
            const std::size_t n = line.size();
            if (n < drawn_) line.append(drawn_ - n, ' ');
            drawn_ = n;
            on_screen_ = true;
        } else {
            std::snprintf(head, sizeof head, "%llu/%llu %s (%d%%), %.1f %s/s", (unsigned long long)done, (unsigned long long)total_, opt_.unit,
                          pct, rate, opt_.unit);
            line = head;
            if (!extra.empty()) line += ", " + std::string(extra);
            line += ", ETA " + eta + "\n";
        }
        std::fputs(line.c_str(), out_);
        std::fflush(out_);
    }

    // Ends the bar's line, so what is printed next starts on a fresh one; the next show() draws anew.
    void interrupt()
    {
        if (!on_screen_) return;
        std::fputc('\n', out_);
        std::fflush(out_);
        on_screen_ = false;
        drawn_ = 0;
        next_ = 0;
    }

    // "1h02m", "3m20s", "13 s".
    static std::string duration(double s)
    {
        char b[32];
        if (!(s < 1e8)) return "-";
        const long long t = (long long)(s + 0.5);
        if (t >= 3600) std::snprintf(b, sizeof b, "%lldh%02lldm", t / 3600, t / 60 % 60);
        else if (t >= 60) std::snprintf(b, sizeof b, "%lldm%02llds", t / 60, t % 60);
        else std::snprintf(b, sizeof b, "%lld s", t);
        return b;
    }

private:
    using clock = std::chrono::steady_clock;
    double seconds() const { return std::chrono::duration<double>(clock::now() - t0_).count(); }

    std::FILE* out_;
    std::uint64_t total_, start_;
    Options opt_;
    bool terminal_;
    clock::time_point t0_;
    double next_ = 0;  // first show() prints at once
    std::size_t drawn_ = 0;
    bool on_screen_ = false;
};
