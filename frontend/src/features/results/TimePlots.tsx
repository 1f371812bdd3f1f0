// Synchronized plots against time: one chart, one grid per signal, a shared axis pointer and zoom.
import type { EChartsCoreOption } from "echarts/core";
import { useMemo } from "react";
import { EChart } from "../../components/EChart";
import { type Columns, seriesAgainstTime } from "../../lib/trajectory";

const RAD_S_TO_RPM = 60 / (2 * Math.PI);
const RAD_TO_DEG = 180 / Math.PI;

// Signal, its plot's title with units, and the factor from the service's SI column to that unit.
export const PLOTTED_SIGNALS = [
  { column: "speed_m_s", title: "Speed (m/s)", scale: 1 },
  { column: "engine_speed_rad_s", title: "Engine speed (rpm)", scale: RAD_S_TO_RPM },
  { column: "fuel_rate_g_s", title: "Fuel rate (g/s)", scale: 1 },
  { column: "lift_cylinder_m", title: "Lift cylinder (m)", scale: 1 },
  { column: "steering_rad", title: "Steering (°)", scale: RAD_TO_DEG },
] as const;

const PLOT_HEIGHT_PX = 120;
const GAP_PX = 34;

export function TimePlots({ columns, cursor_s, onRendered }: { columns: Columns; cursor_s: number; onRendered?: () => void }) {
  const shown = useMemo(
    () =>
      PLOTTED_SIGNALS.map((signal) => ({ ...signal, data: seriesAgainstTime(columns, signal.column, signal.scale) })).filter(
        (signal) => signal.data.length > 0,
      ),
    [columns],
  );
  const option = useMemo((): EChartsCoreOption => {
    const indexes = shown.map((_signal, i) => i);
    return {
      animation: false,
      title: shown.map((signal, i) => ({
        text: signal.title,
        top: i * (PLOT_HEIGHT_PX + GAP_PX),
        left: 8,
        textStyle: { fontSize: 12, fontWeight: "normal", color: "#222" },
      })),
      tooltip: { trigger: "axis", valueFormatter: (value: unknown) => (typeof value === "number" ? value.toFixed(3) : String(value)) },
      axisPointer: { link: [{ xAxisIndex: "all" }] },
      dataZoom: [{ type: "inside", xAxisIndex: indexes }, { type: "slider", xAxisIndex: indexes, bottom: 4, height: 18 }],
      grid: shown.map((_, i) => ({ left: 64, right: 16, top: 20 + i * (PLOT_HEIGHT_PX + GAP_PX), height: PLOT_HEIGHT_PX - 20 })),
      xAxis: shown.map((_, i) => ({
        type: "value",
        gridIndex: i,
        min: "dataMin",
        max: "dataMax",
        name: i === shown.length - 1 ? "time (s)" : "",
        nameLocation: "middle",
        nameGap: 22,
        axisLabel: { show: i === shown.length - 1 },
      })),
      yAxis: shown.map((_, i) => ({ type: "value", gridIndex: i, scale: true, splitNumber: 3 })),
      series: shown.map((signal, i) => ({
        name: signal.title,
        type: "line",
        xAxisIndex: i,
        yAxisIndex: i,
        data: signal.data,
        showSymbol: false,
        // LTTB keeps a 10,000-point signal's peaks while drawing about one point per pixel.
        sampling: "lttb",
        lineStyle: { width: 1.5 },
        // The time slider's instant, on every plot.
        markLine: {
          symbol: "none",
          silent: true,
          animation: false,
          lineStyle: { color: "#c00", type: "dashed" },
          label: { show: false },
          data: [{ xAxis: cursor_s }],
        },
      })),
    };
  }, [shown, cursor_s]);
  const points = shown[0]?.data.length ?? 0;
  return (
    <div data-testid="time-plots" data-points={points} data-signals={shown.length}>
      <EChart option={option} height_px={shown.length * (PLOT_HEIGHT_PX + GAP_PX) + 30} label="Signals against time" onRendered={onRendered} />
    </div>
  );
}
