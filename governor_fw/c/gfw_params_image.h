/* gfw_params_image.h -- mirrors governor_fw/params/eeprom.py (the nonvolatile parameter image:
 * layout, version, CRC-32) and the boot half of governor_fw/params/store.py (ParamStore(),
 * ParamStore.load: which records are taken, which are dropped, which image boots on defaults, and
 * the fault bits it raises). On the parameter table generated from governor_fw/params/table.py
 * (gfw_params_table.h: never edit it, run scripts/gen_c_params.py).
 *
 * Image layout (little-endian; eeprom.py):
 *   offset  size   field
 *   0       4      magic "HGEE"
 *   4       2      format version (u16) = 1
 *   6       2      table version (u16), informational
 *   8       4      write sequence (u32)
 *   12      2      record count N (u16)
 *   14      2      record size (u16) = 21
 *   16      21*N   records: name char[16] (ASCII, NUL padded), type u8 (MAV_PARAM_TYPE: 9 REAL32,
 *                  6 INT32), value 4 bytes (float32 or int32)
 *   16+21N  4      CRC-32 (zlib's) of bytes 0 .. 16+21N-1
 *
 * Boot (gfw_params_load, the Python ParamStore.load), in this order:
 *   no image (GFW_NV_MISSING)                        -> defaults, FAULT_EEPROM_MISSING (a first boot:
 *                                                       not reported, not latched), dirty
 *   unreadable medium (GFW_NV_UNREADABLE)            -> defaults, FAULT_EEPROM_CORRUPT
 *   short, bad magic / format version / record size,
 *   size not the header's, CRC mismatch              -> defaults, FAULT_EEPROM_CORRUPT, dirty, keep_bad
 *   a record of an unknown name, an unknown or wrong
 *   type, or a value out of its range / not one of
 *   its enum values (ParamDef.check)                 -> that record dropped, FAULT_EEPROM_INVALID, dirty
 *   the values together break a cross rule
 *   (table.CONSTRAINTS)                              -> defaults, FAULT_EEPROM_INVALID, dirty
 * Records are keyed by name; a later record of the same name wins (the Python's loop). Values:
 * a float parameter holds table.canon(float32), the shortest decimal of its float32 read as a
 * double (gfw_params_canon), an int or enum parameter its integer, both as double, bit for bit
 * the Python store's values. FAULT_EEPROM_CORRUPT and _INVALID are latched (store.py: until a
 * fault reset or a save of the operator's changes); the firmware reports FAULT_REPORTED as
 * PARAMS_FAULT (gfw_faults.h GFW_F_PARAMS_FAULT).
 *
 * Boot time only, never in the tick: integer work (the CRC bit by bit; per float record, an exact
 * big-number decimal conversion of a few thousand word operations). No allocation, no I/O: the
 * HAL reads the image (gfw_hal_nv_read) into a buffer of GFW_EEPROM_IMAGE_MAX bytes, the largest
 * image this table writes (an image larger than the caller's buffer is the caller's to refuse:
 * the Python reads any size). Every function takes NULL pointers without dereferencing them.
 */
#ifndef GFW_PARAMS_IMAGE_H
#define GFW_PARAMS_IMAGE_H

#include "gfw_params_table.h"
#include "gfw_types.h"

/* parameter types and targets (table.py FLOAT / INT / ENUM, ParamDef.target) */
#define GFW_PARAM_FLOAT 0U
#define GFW_PARAM_INT   1U
#define GFW_PARAM_ENUM  2U
#define GFW_PARAM_TARGET_GOVERNOR 0U
#define GFW_PARAM_TARGET_HAL      1U
#define GFW_PARAM_TARGET_KERNEL   2U
#define GFW_PARAM_TARGET_LINK     3U
#define GFW_PARAM_TARGET_PARAMS   4U
/* cross-rule operators */
#define GFW_PARAM_OP_LT 0U
#define GFW_PARAM_OP_LE 1U
#define GFW_PARAM_OP_NE 2U

/* One row of the table (generated: gfw_params_table.h GFW_PARAM_DEFS_INIT). */
/* A float parameter's default in the table (gfw_params_table.h): d, its table.canon as a double,
 * in the double build; f, the 9-digit float32 literal that rounds to float32(d) exactly, in the
 * float build (GFW_FLOAT32), so neither build rounds the default twice. */
#if defined(GFW_FLOAT32)
#define GFW_PARAM_REAL(d, f) (f)
#else
#define GFW_PARAM_REAL(d, f) (d)
#endif

typedef struct {
    const char *name;        /* 1..16 upper-case ASCII characters */
    uint8_t type;            /* GFW_PARAM_FLOAT / _INT / _ENUM */
    uint8_t target;          /* GFW_PARAM_TARGET_* */
    float min_f;             /* FLOAT: limits, float32 */
    float max_f;
    int32_t min_i;           /* INT / ENUM: limits and default */
    int32_t max_i;
    int32_t default_i;
    gfw_real_t default_value;    /* the default as the store holds it (a float's table.canon) */
    uint32_t options;        /* ENUM: bit (v - min_i) for each named value v */
    const char *field;       /* the GovernorConfig field (or the setting) it maps to */
} gfw_param_def_t;

/* One pair of a cross rule (GFW_PARAM_RULE_PAIRS_INIT): value[a] op value[b]. */
typedef struct {
    uint16_t rule;           /* index into table.CONSTRAINTS */
    uint16_t a;
    uint8_t op;              /* GFW_PARAM_OP_* */
    uint16_t b;
} gfw_param_rule_pair_t;

/* the image format (eeprom.py) */
#define GFW_EEPROM_FORMAT_VERSION 1U
#define GFW_EEPROM_HEADER_SIZE    16U
#define GFW_EEPROM_RECORD_SIZE    21U
#define GFW_EEPROM_CRC_SIZE       4U
#define GFW_EEPROM_IMAGE_MAX      (GFW_EEPROM_HEADER_SIZE + (GFW_EEPROM_RECORD_SIZE * GFW_PARAM_COUNT) + GFW_EEPROM_CRC_SIZE)
#define GFW_MAV_REAL32            9U   /* MAV_PARAM_TYPE_REAL32 */
#define GFW_MAV_INT32             6U   /* MAV_PARAM_TYPE_INT32 */

/* fault bits of the parameter store (store.py FAULT_*, ParamStore.faults) */
#define GFW_PARAMS_FAULT_EEPROM_MISSING  ((uint32_t)1U << 0)   /* no image: first boot */
#define GFW_PARAMS_FAULT_EEPROM_CORRUPT  ((uint32_t)1U << 1)   /* unreadable / truncated / bad header / CRC */
#define GFW_PARAMS_FAULT_EEPROM_INVALID  ((uint32_t)1U << 2)   /* a record dropped, or a cross rule broken */
#define GFW_PARAMS_FAULT_EEPROM_WRITE    ((uint32_t)1U << 3)   /* the last save failed */
#define GFW_PARAMS_FAULT_REPORTED (GFW_PARAMS_FAULT_EEPROM_CORRUPT | GFW_PARAMS_FAULT_EEPROM_INVALID | \
                                   GFW_PARAMS_FAULT_EEPROM_WRITE)
#define GFW_PARAMS_FAULT_LATCHED  (GFW_PARAMS_FAULT_EEPROM_CORRUPT | GFW_PARAMS_FAULT_EEPROM_INVALID)

/* Why an image was refused (the EepromError cases of eeprom.decode, in its order). */
typedef enum {
    GFW_EEPROM_OK = 0,
    GFW_EEPROM_TRUNCATED = 1,         /* shorter than header + CRC */
    GFW_EEPROM_BAD_MAGIC = 2,
    GFW_EEPROM_BAD_VERSION = 3,       /* format version != 1 */
    GFW_EEPROM_BAD_RECORD_SIZE = 4,   /* != 21 */
    GFW_EEPROM_BAD_SIZE = 5,          /* length != 16 + 21 N + 4 */
    GFW_EEPROM_BAD_CRC = 6,
    GFW_EEPROM_UNREADABLE = 7         /* the medium could not be read (no decode) */
} gfw_eeprom_error_t;

/* The store's values after boot (ParamStore: values, saved, faults, sequence). */
typedef struct {
    gfw_real_t value[GFW_PARAM_COUNT];    /* indexed like the table (GFW_PARAM_<NAME>) */
    bool saved[GFW_PARAM_COUNT];      /* the value came from the image */
    uint32_t faults;                  /* GFW_PARAMS_FAULT_* */
    uint32_t sequence;                /* the image's write sequence (0 without a valid image) */
    uint16_t table_version;           /* the image's table version (informational) */
    gfw_eeprom_error_t image_error;   /* why the image was refused, GFW_EEPROM_OK otherwise */
    uint32_t loaded;                  /* records taken */
    uint32_t dropped;                 /* records dropped (unknown name or type, out of range) */
    int32_t broken_rule;              /* the first cross rule the image's values broke, -1 none */
    bool dirty;                       /* the background writes a fresh image (store._dirty) */
    bool keep_bad;                    /* the first save moves the bad image aside (store._keep_bad) */
} gfw_params_t;

/* The table row of parameter i (0 .. GFW_PARAM_COUNT - 1), NULL beyond. Any time. */
const gfw_param_def_t *gfw_param_def(uint32_t i);

/* The index of the parameter named by the 16 bytes of an image record (the name NUL-padded to 16
 * bytes, exactly: eeprom.decode strips trailing NULs only), or -1. Any time. */
int32_t gfw_param_find(const uint8_t name[GFW_PARAM_NAME_MAX]);

/* zlib.crc32(data[0 .. len-1]) (CRC-32/ISO-HDLC, reflected polynomial 0xEDB88320). Any time. */
uint32_t gfw_crc32(const uint8_t *data, uint32_t len);

/* The real value of the IEEE-754 binary64 whose bit pattern is `bits` (a value as the Python
 * reference holds it: the store's values, a host's parameter set). The double build: that double,
 * exactly. The float build: the binary32 nearest to it, rounded half to even with integer
 * operations only (no double arithmetic, no soft-double helper), overflow to +-inf, underflow
 * through the subnormals to +-0, a NaN to a NaN of the same sign. Any time. */
gfw_real_t gfw_real_from_binary64(uint64_t bits);

/* table.canon: the value a float parameter holds, the shortest decimal (6 to 9 significant
 * digits) that float32 rounds to v, as the nearest double; v itself (widened) when none does, and
 * for 0, -0, inf and NaN. Bit for bit the Python's. Boot time (big-number arithmetic). */
gfw_real_t gfw_params_canon(float v);

/* ParamDef.check of parameter i for a candidate value (a record's float32 or int32, widened):
 * true and *out = the value the store holds (canon for a float), or false (not finite, beyond
 * float32, not an integer for an int, out of [min, max], not a named enum value) and *out
 * untouched. Any time. */
bool gfw_param_check(uint32_t i, gfw_real_t value, gfw_real_t *out);

/* The store as constructed (ParamStore.__init__ without a defaults file): every value its table
 * default, nothing saved, no fault. GFW_OK or GFW_E_NULL. Boot time. */
gfw_status_t gfw_params_defaults(gfw_params_t *p);

/* The header checks of eeprom.decode on image[0 .. len-1]: GFW_EEPROM_OK and *count = N, or why
 * it is refused. `image` may be NULL only with len 0. Any time. */
gfw_eeprom_error_t gfw_eeprom_check(const uint8_t *image, uint32_t len, uint32_t *count);

/* Boot: the store from what the HAL read (ParamStore.load after the constructor; the table above).
 * `read`: GFW_NV_IMAGE with image[0 .. len-1], or GFW_NV_MISSING / GFW_NV_UNREADABLE (image
 * ignored). GFW_OK (whatever the image: a bad one is a fault, not an error) or GFW_E_NULL. Boot
 * time, before the control law is configured from the values. */
gfw_status_t gfw_params_load(gfw_params_t *p, gfw_nv_status_t read, const uint8_t *image, uint32_t len);

/* One round of the boot fallback of governor_fw/params/boot.py (boot_config), after the control
 * law refused the configuration built from the values (the application builds and validates it:
 * gfw_config_validate names the refused field, gfw_config_field_name its GovernorConfig name).
 * `field`: that name, NULL when the refusal names none; `tried`: the caller's loop already
 * reverted for this field once. Reverts to its default, and forgets as saved, every governor
 * parameter that came from the image with a value other than its default and that maps to
 * `field` (the part of its table field before a '.': "adaptive_table.kp" maps to
 * "adaptive_table"); when `field` was tried, is NULL, or none maps to it: every such parameter.
 * Then FAULT_EEPROM_INVALID, GFW_OK, *reverted (may be NULL) = how many. GFW_E_RANGE: `field` is
 * "period" (the control period itself is refused: no boot); GFW_E_STATE: nothing left to revert
 * (the defaults themselves are refused: a configuration error, no boot); nothing changed then.
 * GFW_E_NULL for a NULL record. Boot time, after gfw_params_load. */
gfw_status_t gfw_params_boot_revert(gfw_params_t *p, const char *field, bool tried, uint32_t *reverted);

/* The message of cross rule r (table.CONSTRAINTS), "" beyond. Any time. */
const char *gfw_param_rule_message(int32_t r);

#endif /* GFW_PARAMS_IMAGE_H */
