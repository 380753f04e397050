"""The teacher's folder: reference answers to EXERCISES.md (see README.md here).

Delete this folder before handing the exercises out; nothing else needs it."""
