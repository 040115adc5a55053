"""A test host of one FMU instance, driven call by call through fmpy's FMU2Slave."""
from __future__ import annotations

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

OK, WARNING, DISCARD, ERROR, FATAL = range(5)


class Host:
    """One FMU instance driven call by call, its log kept as (status, category, message)."""

    def __init__(self, fmu_dir, kind: str, guid: str | None = None, logging: bool = False) -> None:
        self.md = read_model_description(str(fmu_dir / f"{kind}.fmu"))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[tuple[int, str, str]] = []
        self.slave = FMU2Slave(guid=guid or self.md.guid, unzipDirectory=extract(str(fmu_dir / f"{kind}.fmu")),
                               modelIdentifier=kind, instanceName=kind.lower())
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._keep = fmi2CallbackLoggerTYPE(
            lambda env, name, status, category, message: self.log.append(
                (status, (category or b"").decode(), message.decode())))
        self.slave.instantiate(callbacks=callbacks, loggingOn=logging)

    def status(self, call: str, *args) -> int:
        """The status fmi2<call> returns (fmpy raises for those above warning)."""
        try:
            getattr(self.slave, call)(*args)
        except FMICallException as error:
            return error.status
        return OK

    def initialise(self, **reals: float) -> int:
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        if reals:
            self.slave.setReal([self.vr[n] for n in reals], list(reals.values()))
        return self.status("exitInitializationMode")

    def last(self) -> tuple[int, str, str]:
        return self.log[-1]

    def free(self) -> None:
        self.slave.fmi2FreeInstance(self.slave.component)
