/* OSQP build configuration of the library this extension calls: the osqp wheel's own
 * ext_builtin (OSQP 1.x, builtin algebra, QDLDL, 32-bit OSQPInt, double OSQPFloat, not
 * embedded). Only the public headers of the wheel's codegen_src are compiled against; the
 * functions are resolved at run time from that library (core.cpp, OsqpApi), which checks the
 * version string and the settings layout before the first use. */
#ifndef OSQP_CONFIGURE_H
#define OSQP_CONFIGURE_H
#define OSQP_ALGEBRA_BUILTIN
#endif
