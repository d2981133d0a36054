// One rule for a number with its error, everywhere granwave prints one (terminal, logs; the
// report follows it in Python): the error rounded to two significant digits and the value to
// the same decimal place, `0.5401 ± 0.0011`; a shared power of ten where plain decimals would
// be long, `(5.401 ± 0.011)e-05`. Without a finite positive error, the value to six digits.
#pragma once

#include <string>

namespace granwave {

std::string with_error(double value, double error);

}  // namespace granwave
