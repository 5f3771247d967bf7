/* gfw_nv_file.h -- the nonvolatile parameter image of the Linux host build: the EEPROM file.
 * Mirrors the file side of governor_fw/params/store.py (ParamStore.load: which read is "no image"
 * and which is "unreadable"; ParamStore.save: the bad image moved aside to <path>.bad first) and
 * governor_fw/params/eeprom.py write_atomic (temp file <path>.tmp, fsync, rename, fsync of the
 * directory: after a crash either the old or the new image is on the file, never a mix).
 *
 * gfw_nv_file_read / gfw_nv_file_write have the signatures of gfw_hal_t nv_read / nv_write with
 * ctx = a gfw_nv_file_t (the SocketCAN HAL forwards to them with its own record's `nv`).
 * Linux / POSIX, host code: not a room of the firmware (it does I/O), not part of the MISRA scope.
 */
#ifndef GFW_NV_FILE_H
#define GFW_NV_FILE_H

#include <stddef.h>

#include "gfw_types.h"

#define GFW_NV_PATH_MAX 4096U   /* the EEPROM file's path + ".tmp" / ".bad" and a NUL fit */

typedef struct {
    char path[GFW_NV_PATH_MAX];   /* the EEPROM file */
    char tmp[GFW_NV_PATH_MAX];    /* <path>.tmp: the image being written */
    char bad[GFW_NV_PATH_MAX];    /* <path>.bad: a corrupt image kept aside */
    int last_errno;               /* errno of the last failed read or write, 0 none */
    const char *last_step;        /* what failed ("open", "read", "write", "fsync", "rename", ...) */
    uint32_t writes;              /* images written */
    uint32_t write_errors;        /* writes that failed (the image on file is the old one) */
} gfw_nv_file_t;

/* The record for the EEPROM file `path` (nothing is opened yet). GFW_OK; GFW_E_NULL; GFW_E_RANGE
 * when the path (+ ".tmp") is empty or does not fit GFW_NV_PATH_MAX. */
gfw_status_t gfw_nv_file_init(gfw_nv_file_t *nv, const char *path);

/* gfw_hal_t nv_read: the whole file into buf[0 .. cap-1]. GFW_NV_IMAGE with *len its size;
 * GFW_NV_MISSING when it does not exist (ENOENT: the Python's FileNotFoundError, a first boot);
 * GFW_NV_UNREADABLE for any other failure (a directory, no permission, an I/O error: the
 * Python's OSError) and for a file larger than cap (*len 0 then; last_errno EFBIG). */
gfw_nv_status_t gfw_nv_file_read(void *nv_ctx, uint8_t *buf, uint32_t cap, uint32_t *len);

/* gfw_hal_t nv_write: move_bad: rename the image on file to <path>.bad first (store.py save:
 * a failure, its absence included, fails the write as there); then the atomic replace. true when
 * written; false with last_errno / last_step set, the old image untouched. */
bool gfw_nv_file_write(void *nv_ctx, const uint8_t *image, uint32_t len, bool move_bad);

/* "step: strerror" of the last failure into buf (n bytes with the NUL), "" when none. */
void gfw_nv_file_error(const gfw_nv_file_t *nv, char *buf, size_t n);

#endif /* GFW_NV_FILE_H */
