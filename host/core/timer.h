/* Internal: monotonic wall clock. */
#ifndef COH_CORE_TIMER_H
#define COH_CORE_TIMER_H

double coh_now_seconds(void);

#endif
