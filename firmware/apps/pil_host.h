/**
 * @file pil_host.h
 * @brief The host side of a processor-in-the-loop channel (docs/mcu.md "Processor in the
 *        loop"), shared by the bridges cb_wbc_fw --pil (wbc_fw_pil.c) and cb_joint_fw --pil
 *        (joint_fw_pil.c): the two named pipes DIR/pil_to_image and DIR/pil_from_image (made by
 *        tools/hil/run.py, opened by the image with semihosting), reads bounded by a time-out,
 *        and the histograms of the figures the runs report.
 */
#ifndef PIL_HOST_H
#define PIL_HOST_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    int to_fd, from_fd;
    double timeout_s;  /**< CB_PIL_TIMEOUT_S, default 20 s */
    const char *who;   /**< log prefix, e.g. "cb_wbc_fw" */
    const char *image; /**< e.g. "the WBC image (QEMU)" */
    const char *log;   /**< the image's log file, e.g. "qemu_wbc.log" */
} pil_chan_t;

/** Opens the pipes of DIR (the image must open its ends within the time-out).
 *  @return 0, or -1 with the reason printed. */
int pil_chan_open(pil_chan_t *c, const char *dir, const char *who, const char *image,
                  const char *log);
/** Exactly n bytes from the image within the time-out. 0, or -1 with the reason printed
 *  (what: the message, for the error line). */
int pil_chan_read(pil_chan_t *c, void *buf, size_t n, const char *what);
/** 0, or -1 with the reason printed. */
int pil_chan_write(pil_chan_t *c, const void *buf, size_t n);
/** Sends the 8-byte STOP message `stop_magic` and closes both pipes. */
void pil_chan_close(pil_chan_t *c, uint32_t stop_magic);
double pil_mono_s(void);

/** Histogram: bins of bin_w from 0 (instructions: 40, the counter's resolution; wall: 1 us). */
#define PIL_HIST_BINS 50000
typedef struct {
    uint32_t bin[PIL_HIST_BINS];
    uint64_t n, over;
    double max, bin_w;
} pil_hist_t;
void pil_hist_add(pil_hist_t *h, double v);
/** The upper edge of the bin where a fraction q of the samples is reached; -1 beyond the
 *  range or without samples. */
double pil_hist_q(const pil_hist_t *h, double q);
/** {"p50": .., "p99": .., "max": ..} (null where not known) into buf. */
void pil_hist_json(const pil_hist_t *h, char *buf, size_t len);

#endif /* PIL_HOST_H */
