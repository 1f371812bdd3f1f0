// Synchronized plots against time: one chart, one grid per signal, a shared axis pointer and zoom.
import type { EChartsCoreOption } from "echarts/core";
import type { ECharts } from "echarts/core";
import { useEffect, useMemo, useState } from "react";
import { EChart } from "../../components/EChart";
import { type Columns, seriesAgainstTime, timeToPixel } from "../../lib/trajectory";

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
const GRID_LEFT_PX = 64;
const GRID_RIGHT_PX = 16;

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
      // Wheel and drag zoom all plots together. No slider component: with 10,000-point series it cost about 2 s
      // of the first render here (benchmarks/dashboard_load.py), shadow or not. filterMode "none" keeps the
      // zoom from re-filtering every series on each step; the axes just narrow.
      dataZoom: [{ type: "inside", xAxisIndex: indexes, filterMode: "none" }],
      grid: shown.map((_, i) => ({ left: GRID_LEFT_PX, right: GRID_RIGHT_PX, top: 20 + i * (PLOT_HEIGHT_PX + GAP_PX), height: PLOT_HEIGHT_PX - 20 })),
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
      })),
    };
  }, [shown]);
  // The slider's instant as one line over every plot, placed from the axes' span and the zoom: moving it redraws
  // nothing of the 10,000-point series (a markLine would re-sample every series on each move).
  const [chart, setChart] = useState<ECharts | null>(null);
  const [zoom, setZoom] = useState({ startPercent: 0, endPercent: 100 });
  const [width_px, setWidth] = useState(0);
  useEffect(() => {
    if (!chart) return;
    const zoomed = () => {
      const dataZoom = (chart.getOption().dataZoom as { start?: number; end?: number }[] | undefined)?.[0];
      setZoom({ startPercent: dataZoom?.start ?? 0, endPercent: dataZoom?.end ?? 100 });
    };
    const resized = () => setWidth(chart.getWidth());
    resized();
    chart.on("datazoom", zoomed);
    chart.on("finished", resized);
    return () => {
      chart.off("datazoom", zoomed);
      chart.off("finished", resized);
    };
  }, [chart]);
  const times = shown[0]?.data ?? [];
  const cursor_px =
    times.length > 1 && width_px > 0
      ? timeToPixel(cursor_s, { t0_s: times[0][0], t1_s: times[times.length - 1][0], ...zoom }, { width_px, left_px: GRID_LEFT_PX, right_px: GRID_RIGHT_PX })
      : null;
  const points = shown[0]?.data.length ?? 0;
  return (
    <div data-testid="time-plots" data-points={points} data-signals={shown.length}>
      <EChart option={option} height_px={shown.length * (PLOT_HEIGHT_PX + GAP_PX) + 30} label="Signals against time" onRendered={onRendered} onChart={setChart}>
        {cursor_px !== null ? <div className="chart-cursor" style={{ left: cursor_px }} data-testid="time-cursor" aria-hidden="true" /> : null}
      </EChart>
    </div>
  );
}
