gear: {module: 0.32}
---
gear: {module: 0.40}
