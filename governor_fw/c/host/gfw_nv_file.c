/* gfw_nv_file.c -- the EEPROM file of the Linux host build (gfw_nv_file.h). */
#define _POSIX_C_SOURCE 200809L

#include "gfw_nv_file.h"

#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static bool fail(gfw_nv_file_t *nv, const char *step, int err)
{
    nv->last_errno = err;
    nv->last_step = step;
    return false;
}

gfw_status_t gfw_nv_file_init(gfw_nv_file_t *nv, const char *path)
{
    if (nv == NULL || path == NULL) {
        return GFW_E_NULL;
    }
    const size_t n = strlen(path);
    if (n == 0U || n + sizeof ".tmp" > (size_t)GFW_NV_PATH_MAX) {
        return GFW_E_RANGE;
    }
    memset(nv, 0, sizeof *nv);
    memcpy(nv->path, path, n + 1U);
    (void)snprintf(nv->tmp, sizeof nv->tmp, "%s.tmp", path);
    (void)snprintf(nv->bad, sizeof nv->bad, "%s.bad", path);
    nv->last_step = "";
    return GFW_OK;
}

gfw_nv_status_t gfw_nv_file_read(void *nv_ctx, uint8_t *buf, uint32_t cap, uint32_t *len)
{
    gfw_nv_file_t *nv = (gfw_nv_file_t *)nv_ctx;
    if (len != NULL) {
        *len = 0U;
    }
    if (nv == NULL || len == NULL || (buf == NULL && cap > 0U)) {
        return GFW_NV_UNREADABLE;
    }
    const int fd = open(nv->path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        const int err = errno;
        (void)fail(nv, "open", err);
        return err == ENOENT ? GFW_NV_MISSING : GFW_NV_UNREADABLE;
    }
    gfw_nv_status_t status = GFW_NV_IMAGE;
    uint32_t got = 0U;
    for (;;) {
        uint8_t extra;
        /* one byte more than the buffer holds tells "larger than cap" from "exactly cap" */
        uint8_t *dst = got < cap ? &buf[got] : &extra;
        const size_t want = got < cap ? (size_t)(cap - got) : 1U;
        const ssize_t r = read(fd, dst, want);
        if (r < 0) {
            if (errno == EINTR) {
                continue;
            }
            (void)fail(nv, "read", errno);   /* EISDIR for a directory, EIO ... */
            status = GFW_NV_UNREADABLE;
            break;
        }
        if (r == 0) {
            break;
        }
        if (got >= cap) {
            (void)fail(nv, "read", EFBIG);
            status = GFW_NV_UNREADABLE;
            break;
        }
        got += (uint32_t)r;
    }
    (void)close(fd);
    if (status == GFW_NV_IMAGE) {
        *len = got;
        nv->last_errno = 0;
        nv->last_step = "";
    }
    return status;
}

/* write all of data to fd (EINTR and short writes retried) */
static int write_all(int fd, const uint8_t *data, uint32_t len)
{
    uint32_t done = 0U;
    while (done < len) {
        const ssize_t w = write(fd, &data[done], (size_t)(len - done));
        if (w < 0) {
            if (errno == EINTR) {
                continue;
            }
            return errno;
        }
        done += (uint32_t)w;
    }
    return 0;
}

/* fsync the directory holding path (the rename is durable only then) */
static int sync_directory(const char *path)
{
    char copy[GFW_NV_PATH_MAX];
    (void)snprintf(copy, sizeof copy, "%s", path);
    const int dfd = open(dirname(copy), O_RDONLY | O_CLOEXEC);
    if (dfd < 0) {
        return errno;
    }
    int err = 0;
    if (fsync(dfd) != 0) {
        err = errno;
    }
    (void)close(dfd);
    return err;
}

static bool write_failed(gfw_nv_file_t *nv, const char *step, int err)
{
    nv->write_errors++;
    return fail(nv, step, err);
}

bool gfw_nv_file_write(void *nv_ctx, const uint8_t *image, uint32_t len, bool move_bad)
{
    gfw_nv_file_t *nv = (gfw_nv_file_t *)nv_ctx;
    if (nv == NULL || (image == NULL && len > 0U)) {
        return false;
    }
    if (move_bad && rename(nv->path, nv->bad) != 0) {
        return write_failed(nv, "rename to .bad", errno);
    }
    const int fd = open(nv->tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
        return write_failed(nv, "open", errno);
    }
    int err = write_all(fd, image, len);
    const char *step = "write";
    if (err == 0 && fsync(fd) != 0) {
        err = errno;
        step = "fsync";
    }
    if (close(fd) != 0 && err == 0) {
        err = errno;
        step = "close";
    }
    if (err != 0) {
        (void)unlink(nv->tmp);
        return write_failed(nv, step, err);
    }
    if (rename(nv->tmp, nv->path) != 0) {
        err = errno;
        (void)unlink(nv->tmp);
        return write_failed(nv, "rename", err);
    }
    err = sync_directory(nv->path);
    if (err != 0) {
        return write_failed(nv, "fsync of the directory", err);
    }
    nv->writes++;
    nv->last_errno = 0;
    nv->last_step = "";
    return true;
}

void gfw_nv_file_error(const gfw_nv_file_t *nv, char *buf, size_t n)
{
    if (buf == NULL || n == 0U) {
        return;
    }
    buf[0] = '\0';
    if (nv != NULL && nv->last_errno != 0) {
        (void)snprintf(buf, n, "%s: %s", nv->last_step, strerror(nv->last_errno));
    }
}
