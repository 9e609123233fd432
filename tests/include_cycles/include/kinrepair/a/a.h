// Fixture: module a includes module b.
#pragma once
#include "kinrepair/b/b.h"
