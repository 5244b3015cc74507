"""Child processes of a mutate.py trace run record their lines under the context of the test that started them."""
import os

if os.environ.get("MMGEN_TRACE_CONTEXT") is not None and os.environ.get("MMGEN_TRACE_DATA"):
    import atexit

    import coverage

    _cov = coverage.Coverage(data_file=os.environ["MMGEN_TRACE_DATA"], data_suffix=True,
                             include=os.environ["MMGEN_TRACE_INCLUDE"].split(os.pathsep), config_file=False)
    # a child that stops before importing a traced file must not say so on its stderr (the tests read it)
    _cov.set_option("run:disable_warnings", ["no-data-collected", "module-not-imported", "module-not-measured",
                                            "already-imported", "include-ignored", "couldnt-parse", "no-ctracer"])
    _cov.start()
    _cov.switch_context(os.environ["MMGEN_TRACE_CONTEXT"])

    def _save():
        _cov.stop()
        _cov.save()

    atexit.register(_save)
