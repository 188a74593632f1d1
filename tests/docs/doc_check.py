"""What every docs check ends with: each failure on its own FAIL line and exit status 1, or the one line
saying what was checked and 0."""


def verdict(failures, checked):
    for failure in failures:
        print("FAIL:", failure)
    if failures:
        return 1
    print(checked)
    return 0
