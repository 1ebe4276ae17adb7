/**
 * @file cb_status.h
 * @brief The one status enum of the project: 0 is success, negative is failure
 *        (STYLE.md #6), and the assertion hook that records file and line.
 */
#ifndef CB_STATUS_H
#define CB_STATUS_H

typedef enum {
    CB_OK = 0,
    CB_ERR_ARG = -1,         /**< NULL pointer or invalid argument */
    CB_ERR_NAN = -2,         /**< NaN or Inf in an input */
    CB_ERR_RANGE = -3,       /**< a value outside its documented range */
    CB_ERR_SINGULAR = -4,    /**< a matrix that had to be inverted is (near) singular */
    CB_ERR_TIMEOUT = -5,     /**< a deadline or watchdog expired */
    CB_ERR_FRAME = -6,       /**< malformed / unknown / out-of-order bus frame */
    CB_ERR_STATE = -7,       /**< not allowed in the current mode */
    CB_ERR_IO = -8,          /**< transport error (socket, shared memory) */
    CB_ERR_UNSUPPORTED = -9, /**< feature not available on this platform / kernel */
    CB_ERR_FAULT = -10,      /**< a latched fault prevents the operation */
} cb_status_t;

/** Short, stable name of a status code ("CB_ERR_NAN"). Never NULL. */
const char *cb_status_str(int status);

/** Records the first failed assertion (file, line), counts it and calls the image's handler
 *  (cb_assert.h: the image goes to its safe state and reports); hot paths stay lean. */
void cb_assert_failed(const char *file, int line, const char *expr);
/** Last recorded assertion failure, or NULL if none. */
const char *cb_assert_last(int *line);

#define CB_ASSERT(expr) ((expr) ? (void)0 : cb_assert_failed(__FILE__, __LINE__, #expr))

#endif /* CB_STATUS_H */
